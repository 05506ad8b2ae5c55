"""3-D vectors, rotations and rigid-body inertias as tuples of floats: the algebra of the serial core.

A vector is a 3-tuple, a rotation matrix a 9-tuple in row-major order, a symmetric 3x3 matrix the
6-tuple (xx, yy, zz, xy, xz, yz), and a rigid body's spatial inertia about a point O the 10-tuple
(m, h_x, h_y, h_z, I_xx, I_yy, I_zz, I_xy, I_xz, I_yz): mass m, first moment h = m c (c the centre
of mass relative to O) and rotational inertia I_O about O. A spatial motion (omega, v) or force
(n, f) is a pair of 3-tuples, angular part first (Featherstone, *Rigid Body Dynamics Algorithms*,
2008, Ch. 2): v is the velocity of the body point at O, n the moment about O.

The functions are leaves (``model.jit.leaf``): LLVM inlines them, so tuples stay in registers.
"""

from __future__ import annotations

from .jit import kernel, leaf

ZERO = (0.0, 0.0, 0.0)
IDENTITY = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
NO_INERTIA = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@leaf
def add(a, b):
    """a + b."""
    return a[0] + b[0], a[1] + b[1], a[2] + b[2]


@leaf
def sub(a, b):
    """a - b."""
    return a[0] - b[0], a[1] - b[1], a[2] - b[2]


@leaf
def axpy(a, s, b):
    """a + s b."""
    return a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]


@leaf
def dot(a, b):
    """a . b."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@leaf
def cross(a, b):
    """a x b."""
    return a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]


@kernel
def row3(a, i):
    """The 3-vector a[i, :] of an (n, 3) array."""
    return a[i, 0], a[i, 1], a[i, 2]


@kernel
def put3(a, i, v):
    """a[i, :] = v."""
    a[i, 0] = v[0]
    a[i, 1] = v[1]
    a[i, 2] = v[2]


@kernel
def mat3(a, i):
    """The rotation a[i] of an (n, 3, 3) array, as a row-major 9-tuple."""
    return (a[i, 0, 0], a[i, 0, 1], a[i, 0, 2], a[i, 1, 0], a[i, 1, 1], a[i, 1, 2],
            a[i, 2, 0], a[i, 2, 1], a[i, 2, 2])


@kernel
def put_mat3(a, i, R):
    """a[i] = R (a row-major 9-tuple)."""
    for r in range(3):
        for c in range(3):
            a[i, r, c] = R[3 * r + c]


@kernel
def vec3(a):
    """The 3-vector of a (3,) array."""
    return a[0], a[1], a[2]


@kernel
def mat33(a):
    """The rotation of a (3, 3) array, as a row-major 9-tuple."""
    return a[0, 0], a[0, 1], a[0, 2], a[1, 0], a[1, 1], a[1, 2], a[2, 0], a[2, 1], a[2, 2]


@leaf
def mat_vec(R, v):
    """R v."""
    return (R[0] * v[0] + R[1] * v[1] + R[2] * v[2],
            R[3] * v[0] + R[4] * v[1] + R[5] * v[2],
            R[6] * v[0] + R[7] * v[1] + R[8] * v[2])


@leaf
def mat_mul(A, B):
    """A B."""
    return (A[0] * B[0] + A[1] * B[3] + A[2] * B[6], A[0] * B[1] + A[1] * B[4] + A[2] * B[7],
            A[0] * B[2] + A[1] * B[5] + A[2] * B[8],
            A[3] * B[0] + A[4] * B[3] + A[5] * B[6], A[3] * B[1] + A[4] * B[4] + A[5] * B[7],
            A[3] * B[2] + A[4] * B[5] + A[5] * B[8],
            A[6] * B[0] + A[7] * B[3] + A[8] * B[6], A[6] * B[1] + A[7] * B[4] + A[8] * B[7],
            A[6] * B[2] + A[7] * B[5] + A[8] * B[8])


@leaf
def rotate_about(B, z, a, c, s):
    """B Rot(a, theta) for a rotation B, a unit axis a, z = B a, c = cos theta, s = sin theta.

    Rodrigues: Rot(a, theta) = c 1 + s [a]x + (1 - c) a a^T, and B [a]x = [B a]x B, so column k of
    the product is c b_k + s z x b_k + (1 - c) a_k z, b_k the k-th column of B.
    """
    t = 1.0 - c
    b0 = (B[0], B[3], B[6])
    b1 = (B[1], B[4], B[7])
    b2 = (B[2], B[5], B[8])
    x0, x1, x2 = cross(z, b0), cross(z, b1), cross(z, b2)
    return (c * b0[0] + s * x0[0] + t * a[0] * z[0], c * b1[0] + s * x1[0] + t * a[1] * z[0],
            c * b2[0] + s * x2[0] + t * a[2] * z[0],
            c * b0[1] + s * x0[1] + t * a[0] * z[1], c * b1[1] + s * x1[1] + t * a[1] * z[1],
            c * b2[1] + s * x2[1] + t * a[2] * z[1],
            c * b0[2] + s * x0[2] + t * a[0] * z[2], c * b1[2] + s * x1[2] + t * a[1] * z[2],
            c * b2[2] + s * x2[2] + t * a[2] * z[2])


@leaf
def sym_vec(S, v):
    """S v for a symmetric S = (xx, yy, zz, xy, xz, yz)."""
    return (S[0] * v[0] + S[3] * v[1] + S[4] * v[2],
            S[3] * v[0] + S[1] * v[1] + S[5] * v[2],
            S[4] * v[0] + S[5] * v[1] + S[2] * v[2])


@leaf
def rotate_sym(R, S):
    """R S R^T for a rotation R and a symmetric S, both as tuples; returns the symmetric 6-tuple."""
    # T = R S (rows t0, t1, t2); (R S R^T)_ij = t_i . r_j
    r0, r1, r2 = (R[0], R[1], R[2]), (R[3], R[4], R[5]), (R[6], R[7], R[8])
    t0 = (r0[0] * S[0] + r0[1] * S[3] + r0[2] * S[4], r0[0] * S[3] + r0[1] * S[1] + r0[2] * S[5],
          r0[0] * S[4] + r0[1] * S[5] + r0[2] * S[2])
    t1 = (r1[0] * S[0] + r1[1] * S[3] + r1[2] * S[4], r1[0] * S[3] + r1[1] * S[1] + r1[2] * S[5],
          r1[0] * S[4] + r1[1] * S[5] + r1[2] * S[2])
    t2 = (r2[0] * S[0] + r2[1] * S[3] + r2[2] * S[4], r2[0] * S[3] + r2[1] * S[1] + r2[2] * S[5],
          r2[0] * S[4] + r2[1] * S[5] + r2[2] * S[2])
    return dot(t0, r0), dot(t1, r1), dot(t2, r2), dot(t0, r1), dot(t0, r2), dot(t1, r2)


@leaf
def body_inertia(m, c, Ic):
    """Spatial inertia 10-tuple about O of a body of mass m, centre of mass c (from O) and inertia Ic about c.

    I_O = I_c + m (|c|^2 1 - c c^T) (parallel axes), h = m c.
    """
    cc = dot(c, c)
    return (m, m * c[0], m * c[1], m * c[2],
            Ic[0] + m * (cc - c[0] * c[0]), Ic[1] + m * (cc - c[1] * c[1]), Ic[2] + m * (cc - c[2] * c[2]),
            Ic[3] - m * c[0] * c[1], Ic[4] - m * c[0] * c[2], Ic[5] - m * c[1] * c[2])


@kernel
def inertia10(a, i):
    """The spatial inertia a[i, :] of an (n, 10) array."""
    return (a[i, 0], a[i, 1], a[i, 2], a[i, 3], a[i, 4], a[i, 5], a[i, 6], a[i, 7], a[i, 8], a[i, 9])


@leaf
def add_inertia(A, B):
    """The inertia of two bodies rigidly joined (both about the same point)."""
    return (A[0] + B[0], A[1] + B[1], A[2] + B[2], A[3] + B[3], A[4] + B[4],
            A[5] + B[5], A[6] + B[6], A[7] + B[7], A[8] + B[8], A[9] + B[9])


@leaf
def inertia_times(I, w, v):
    """The spatial force (n, f) = I (w, v): n = I_O w + h x v, f = m v - h x w."""
    h = (I[1], I[2], I[3])
    S = (I[4], I[5], I[6], I[7], I[8], I[9])
    n = add(sym_vec(S, w), cross(h, v))
    hw = cross(h, w)
    return n, (I[0] * v[0] - hw[0], I[0] * v[1] - hw[1], I[0] * v[2] - hw[2])
