"""Generic compiled core of a serial chain of n revolute joints: kinematics, RNEA, CRBA, forward dynamics.

The chain's constants and workspace are the records of ``model.chain`` (``Chain``, ``ChainData``).
Everything is computed in the base frame, with spatial vectors about the base origin O
(``model.spatial``: angular part first). Joint i turns about the line through p_i along z_i, so its
motion axis is S_i = (z_i, p_i x z_i), and (Featherstone, *Rigid Body Dynamics Algorithms*, 2008):

- velocity and acceleration of link i (RNEA forward pass), V_0 = 0, A_0 = (0, -g):
      V_i = V_(i-1) + S_i qd_i,   A_i = A_(i-1) + S_i qdd_i + (V_i x S_i) qd_i;
- link i's force and the joint torque (backward pass):
      F_i = I_i A_i + V_i x* (I_i V_i),   tau_i = S_i . sum_(k >= i) F_k,
  which is Eq. (2.1)'s M(q) qdd + C(q, qd) qd + G(q) (G at qd = qdd = 0, C qd + G at qdd = 0);
- M by the composite-rigid-body algorithm: M_ij = S_i . (sum_(k >= j) I_k) S_j for i <= j.

Each link's inertia about O is computed once per posture (``link_inertias``), so the composite
inertias are plain sums and every pass is 3-vector arithmetic: no 6x6 matrix is formed. The
end-effector Jacobian is the base-aligned frame Jacobian (Pinocchio's LOCAL_WORLD_ALIGNED): column k
is (z_k x (p_e - p_k); z_k), linear rows first. A planar arm is the case of z axes (``chain.planar_chain``).

Kernels (``kernel``: inlined into their caller) take the records and write into ``ChainData``; the
entries (``entry``: called from Python) and the allocating functions at the end wrap them.
"""

from __future__ import annotations

import math

import numpy as np

from .chain import RX, RY, RZ, Chain, chain_data, friction_coefficients
from .jit import entry, kernel, leaf
from .spatial import (
    IDENTITY,
    NO_INERTIA,
    ZERO,
    add,
    add_inertia,
    axpy,
    body_inertia,
    cross,
    dot,
    inertia10,
    inertia_times,
    mat3,
    mat33,
    mat_mul,
    mat_vec,
    put3,
    put_mat3,
    rotate_about,
    rotate_sym,
    row3,
    sub,
    vec3,
)

# ---------------------------------------------------------------------------------------------
# One joint, one link: the building blocks of the passes.


@kernel
def joint_frame(R, p, Rj, pj, a, kind, rotated, qi):
    """(R_i, p_i, z_i): joint i's frame and axis from its parent's frame (R, p), at the joint angle qi.

    (Rj, pj) is the joint's placement in its parent, a its axis, ``kind`` RX, RY, RZ or UNALIGNED;
    base_T_i = base_T_parent * placement_i * Rot(a, q_i), and the rotation fixes its axis, so
    z_i = R Rj a. RX, RY and RZ joints and unrotated placements take a short path.
    """
    p = add(p, mat_vec(R, pj))
    B = mat_mul(R, Rj) if rotated else R
    c, s = math.cos(qi), math.sin(qi)
    if kind == RZ:  # columns (c b0 + s b1, c b1 - s b0, b2)
        z = (B[2], B[5], B[8])
        R = (c * B[0] + s * B[1], c * B[1] - s * B[0], B[2], c * B[3] + s * B[4], c * B[4] - s * B[3], B[5],
             c * B[6] + s * B[7], c * B[7] - s * B[6], B[8])
    elif kind == RX:  # (b0, c b1 + s b2, c b2 - s b1)
        z = (B[0], B[3], B[6])
        R = (B[0], c * B[1] + s * B[2], c * B[2] - s * B[1], B[3], c * B[4] + s * B[5], c * B[5] - s * B[4],
             B[6], c * B[7] + s * B[8], c * B[8] - s * B[7])
    elif kind == RY:  # (c b0 - s b2, b1, c b2 + s b0)
        z = (B[1], B[4], B[7])
        R = (c * B[0] - s * B[2], B[1], c * B[2] + s * B[0], c * B[3] - s * B[5], B[4], c * B[5] + s * B[3],
             c * B[6] - s * B[8], B[7], c * B[8] + s * B[6])
    else:
        z = mat_vec(B, a)
        R = rotate_about(B, z, a, c, s)
    return R, p, z


@kernel
def next_frame(chain, i, R, p, qi):
    """``joint_frame`` of the chain's joint i."""
    return joint_frame(R, p, mat3(chain.joint_R, i), row3(chain.joint_p, i), row3(chain.axis, i),
                       chain.axis_kind[i], chain.rotated[i], qi)


@kernel
def link_inertia(R, p, m, com, Ic):
    """(c, I): a link's centre of mass and its spatial inertia about the base origin, in its joint's frame (R, p).

    m, com (in the joint frame) and Ic (about the centre of mass, joint axes, a symmetric 6-tuple) are the link's.
    """
    c = add(p, mat_vec(R, com))
    return c, body_inertia(m, c, rotate_sym(R, Ic))


@kernel
def link_of(chain, i):
    """(m, com, Ic) of the chain's link i (Ic as a symmetric 6-tuple)."""
    I = chain.inertia
    return chain.mass[i], row3(chain.com, i), (I[i, 0, 0], I[i, 1, 1], I[i, 2, 2], I[i, 0, 1], I[i, 0, 2], I[i, 1, 2])


@kernel
def motion_step(w, v, al, a, z, s, qdi, qddi):
    """V_i = V_(i-1) + S_i qd_i and A_i = A_(i-1) + S_i qdd_i + (V_i x S_i) qd_i for S_i = (z, s) (module docstring).

    V = (w, v), A = (al, a); (w, v) x (z, s) = (w x z, w x s + v x z).
    """
    w = axpy(w, qdi, z)
    v = axpy(v, qdi, s)
    al = axpy(axpy(al, qddi, z), qdi, cross(w, z))
    a = axpy(axpy(a, qddi, s), qdi, add(cross(w, s), cross(v, z)))
    return w, v, al, a


@kernel
def link_force(I, w, v, al, a):
    """F = I A + V x* (I V), the force that moves a body of inertia I at velocity V = (w, v), acceleration A = (al, a).

    (w, v) x* (n, f) = (w x n + v x f, w x f).
    """
    hn, hf = inertia_times(I, w, v)  # momentum
    fn, ff = inertia_times(I, al, a)
    return add(fn, add(cross(w, hn), cross(v, hf))), add(ff, cross(w, hf))


@kernel
def put6(a, i, n, f):
    """a[i, :] = (n, f)."""
    a[i, 0], a[i, 1], a[i, 2] = n
    a[i, 3], a[i, 4], a[i, 5] = f


@kernel
def put10(a, i, I):
    """a[i, :] = I (a 10-tuple)."""
    for k in range(10):
        a[i, k] = I[k]


# ---------------------------------------------------------------------------------------------
# Kinematics.


@kernel
def forward_kinematics(chain, data, q):
    """Every joint frame (data.R, data.p), axis z and s = p x z, and the end-effector frame at q (``joint_frame``)."""
    R, p = IDENTITY, ZERO
    for i in range(chain.n):
        R, p, z = next_frame(chain, i, R, p, q[i])
        put_mat3(data.R, i, R)
        put3(data.p, i, p)
        put3(data.z, i, z)
        put3(data.s, i, cross(p, z))
    E = mat_mul(R, mat33(chain.ee_R))
    pe = add(p, mat_vec(R, vec3(chain.ee_p)))
    for r in range(3):
        data.ee_p[r] = pe[r]
        for c in range(3):
            data.ee_R[r, c] = E[3 * r + c]


@kernel
def frame_jacobian(chain, data):
    """data.J: the end-effector's base-aligned frame Jacobian (6, n), linear rows first, after forward_kinematics.

    Column k is (z_k x (p_e - p_k); z_k), so J qd = (velocity of the end-effector point; angular velocity).
    """
    pe = vec3(data.ee_p)
    for k in range(chain.n):
        z = row3(data.z, k)
        v = cross(z, sub(pe, row3(data.p, k)))
        for r in range(3):
            data.J[r, k] = v[r]
            data.J[3 + r, k] = z[r]


@kernel
def frame_bias_acceleration(chain, data, qd):
    """data.a_ee = J-dot qd: the end-effector's classical acceleration at qdd = 0 (linear; angular).

    After forward_kinematics. The spatial acceleration A = sum_i (V_i x S_i) qd_i of the RNEA's forward
    pass without gravity gives the acceleration of the end-effector point p_e as
    a_O + alpha x p_e + omega x v_e, with v_e = v_O + omega x p_e (Pinocchio's classical acceleration).
    """
    w, v, al, a = ZERO, ZERO, ZERO, ZERO
    for i in range(chain.n):
        w, v, al, a = motion_step(w, v, al, a, row3(data.z, i), row3(data.s, i), qd[i], 0.0)
    pe = vec3(data.ee_p)
    lin = add(add(a, cross(al, pe)), cross(w, add(v, cross(w, pe))))
    for r in range(3):
        data.a_ee[r] = lin[r]
        data.a_ee[3 + r] = al[r]


@kernel
def kinematic_hessian(chain, data):
    """data.dJ[:, k, l] = d J[:, k] / d q_l, after frame_jacobian.

    dz_k/dq_l = z_l x z_k for l < k and 0 otherwise, and d p_e/dq_l = z_l x (p_e - p_l), so the linear
    rows are z_min(k,l) x J_lin[:, max(k, l)] and the angular rows z_l x z_k for l < k, else 0.
    """
    n = chain.n
    for k in range(n):
        for l in range(n):
            lo, hi = min(k, l), max(k, l)
            zl = row3(data.z, lo)
            lin = cross(zl, (data.J[0, hi], data.J[1, hi], data.J[2, hi]))
            ang = cross(zl, row3(data.z, k)) if l < k else ZERO
            for r in range(3):
                data.dJ[r, k, l] = lin[r]
                data.dJ[3 + r, k, l] = ang[r]


@kernel
def planar_kinematics(chain, data, q, hessian):
    """``forward_kinematics``, ``frame_jacobian`` and (if ``hessian``) ``kinematic_hessian`` of a planar chain
    (``chain.planar``).

    Every axis is z = (0, 0, 1) and no placement rotates, so joint i's frame turns by theta_i = q_1 + ... + q_i
    about z: p_i = p_(i-1) + Rot(theta_(i-1)) pj_i, the linear Jacobian column is z x (p_e - p_k) =
    (-(p_e - p_k)_y, (p_e - p_k)_x, 0), the angular one z, and dJ_lin[:, k, l] = z x J_lin[:, max(k, l)] =
    (-J_y, J_x, 0), the angular rows 0. Writes data.p, z, ee_p, ee_R, J and dJ (rows 3..5 of dJ stay 0), not R, s.
    """
    n = chain.n
    th, c, s = 0.0, 1.0, 0.0
    px, py, pz = 0.0, 0.0, 0.0
    for i in range(n):
        pjx, pjy = chain.joint_p[i, 0], chain.joint_p[i, 1]
        px, py, pz = px + c * pjx - s * pjy, py + s * pjx + c * pjy, pz + chain.joint_p[i, 2]
        data.p[i, 0], data.p[i, 1], data.p[i, 2] = px, py, pz
        data.z[i, 0], data.z[i, 1], data.z[i, 2] = 0.0, 0.0, 1.0
        th += q[i]
        c, s = math.cos(th), math.sin(th)
    E = mat_mul((c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0), mat33(chain.ee_R))
    ex, ey = chain.ee_p[0], chain.ee_p[1]
    pex, pey = px + c * ex - s * ey, py + s * ex + c * ey
    data.ee_p[0], data.ee_p[1], data.ee_p[2] = pex, pey, pz + chain.ee_p[2]
    for r in range(3):
        for k in range(3):
            data.ee_R[r, k] = E[3 * r + k]
    J, dJ = data.J, data.dJ
    for k in range(n):
        J[0, k], J[1, k], J[2, k] = -(pey - data.p[k, 1]), pex - data.p[k, 0], 0.0
        J[3, k], J[4, k], J[5, k] = 0.0, 0.0, 1.0
    if not hessian:
        return
    for k in range(n):
        for l in range(n):
            hi = max(k, l)
            dJ[0, k, l], dJ[1, k, l], dJ[2, k, l] = -J[1, hi], J[0, hi], 0.0


# ---------------------------------------------------------------------------------------------
# Dynamics, Eq. (2.1).


@kernel
def chain_kinematics(chain, data, q, hessian):
    """Frames, j (data.J) and, if ``hessian``, dj/dq (data.dJ) of a chain at q: ``forward_kinematics``,
    ``frame_jacobian`` and ``kinematic_hessian``, or ``planar_kinematics`` of a planar chain (``chain.planar``)."""
    if chain.planar:
        planar_kinematics(chain, data, q, hessian)
    else:
        forward_kinematics(chain, data, q)
        frame_jacobian(chain, data)
        if hessian:
            kinematic_hessian(chain, data)


@kernel
def jacobian_derivative_along(data, wl, wa, x, n, transpose, out):
    """out[c] = (wl, wa) . sum_l dJ[:, c, l] x_l, the derivative of the frame Jacobian's column c along x weighted by
    the 3-vectors wl (linear rows) and wa (angular rows); with ``transpose`` out[k] = (wl, wa) . sum_c dJ[:, c, k] x_c.

    After frame_jacobian, in O(n) and without the Hessian (``kinematic_hessian``): its linear rows
    dJ_lin[:, c, l] = z_min(c,l) x J_lin[:, max(c,l)] are symmetric in (c, l), so both sums are
    W_<c x J_lin[:, c] + z_c x U_>=c with W_<c = sum_(l<c) x_l z_l and U_>=c = sum_(l>=c) x_l J_lin[:, l]; its
    angular rows [l < c] z_l x z_c give W_<c x z_c, and transposed z_k x Y_>k with Y_>k = sum_(c>k) x_c z_c.
    """
    U, Y, W = ZERO, ZERO, ZERO
    for l in range(n):
        U = axpy(U, x[l], (data.J[0, l], data.J[1, l], data.J[2, l]))
        Y = axpy(Y, x[l], row3(data.z, l))
    for c in range(n):
        z, Jc = row3(data.z, c), (data.J[0, c], data.J[1, c], data.J[2, c])
        lin = add(cross(W, Jc), cross(z, U))
        if transpose:
            Y = axpy(Y, -x[c], z)
            ang = cross(z, Y)
        else:
            ang = cross(W, z)
        out[c] = dot(wl, lin) + dot(wa, ang)
        W = axpy(W, x[c], z)
        U = axpy(U, -x[c], Jc)


@kernel
def link_inertias(chain, data):
    """Each link's centre of mass (data.c) and spatial inertia about the base origin (data.Io), after FK."""
    for i in range(chain.n):
        m, com, Ic = link_of(chain, i)
        c, I = link_inertia(mat3(data.R, i), row3(data.p, i), m, com, Ic)
        put3(data.c, i, c)
        put10(data.Io, i, I)


@kernel
def rnea(chain, data, qd, qdd, gravity):
    """data.tau = M(q) qdd + C(q, qd) qd + gravity * G(q) by recursive Newton-Euler (module docstring), Eq. (2.1).

    After forward_kinematics and link_inertias at q; ``gravity`` scales the gravity field (1.0 or 0.0).
    """
    g = chain.gravity
    w, v, al = ZERO, ZERO, ZERO
    a = (-gravity * g[0], -gravity * g[1], -gravity * g[2])
    for i in range(chain.n):
        w, v, al, a = motion_step(w, v, al, a, row3(data.z, i), row3(data.s, i), qd[i], qdd[i])
        fn, ff = link_force(inertia10(data.Io, i), w, v, al, a)
        put6(data.f, i, fn, ff)
    Fn, Ff = ZERO, ZERO
    for i in range(chain.n - 1, -1, -1):
        Fn = add(Fn, (data.f[i, 0], data.f[i, 1], data.f[i, 2]))
        Ff = add(Ff, (data.f[i, 3], data.f[i, 4], data.f[i, 5]))
        data.tau[i] = dot(row3(data.z, i), Fn) + dot(row3(data.s, i), Ff)


@kernel
def crba(chain, data):
    """data.M = M(q) of Eq. (2.1) by the composite-rigid-body algorithm (module docstring), after link_inertias."""
    composite = NO_INERTIA
    for j in range(chain.n - 1, -1, -1):
        composite = add_inertia(composite, inertia10(data.Io, j))
        Fn, Ff = inertia_times(composite, row3(data.z, j), row3(data.s, j))
        for i in range(j + 1):
            mij = dot(row3(data.z, i), Fn) + dot(row3(data.s, i), Ff)
            data.M[i, j] = mij
            data.M[j, i] = mij


@kernel
def planar_dynamics_terms(chain, data, q, qd):
    """data.M = M(q) and data.tau = C(q, qd) qd + G(q) of Eq. (2.1), a planar chain (``chain.planar``), two sweeps.

    Every axis is z and no placement rotates, so each link turns in a plane z = const at the angle
    theta_i = q_1 + ... + q_i; only the x, y parts of the positions and of gravity and each link's I_zz act on
    the joints. At qdd = 0 the links have no angular acceleration, so (Newton-Euler in the plane, from the base)
    the joint origins accelerate as a_(i+1) = a_i - omega_i^2 (p_(i+1) - p_i) from a_1 = -g, with omega_i =
    qd_1 + ... + qd_i, and the centre of mass c_i of link i as a_i - omega_i^2 (c_i - p_i); its force is
    F_i = m_i a(c_i) and its moment about c_i is 0. From the tip, f_i = F_i + f_(i+1) and the moment about p_i,
    n_i = (c_i - p_i) x F_i + n_(i+1) + (p_(i+1) - p_i) x f_(i+1), is tau_i. M by composite bodies about p_j
    (CRBA in the plane): M_ij = B_j + (p_j - p_i) . H_j for i <= j, with H_j = sum_(k >= j) m_k (c_k - p_j) and
    B_j = sum_(k >= j) (m_k |c_k - p_j|^2 + I_zz,k), shifted from p_(j+1) to p_j. Writes data.p, data.c and data.f
    (F, c - p).
    """
    n = chain.n
    th, c, s = 0.0, 1.0, 0.0
    px = py = w = 0.0
    ax, ay = -chain.gravity[0], -chain.gravity[1]
    f = data.f
    for i in range(n):
        pjx, pjy = chain.joint_p[i, 0], chain.joint_p[i, 1]
        dx, dy = c * pjx - s * pjy, s * pjx + c * pjy  # p_i - p_(i-1)
        ax, ay = ax - w * w * dx, ay - w * w * dy
        px, py = px + dx, py + dy
        th += q[i]
        c, s = math.cos(th), math.sin(th)
        w += qd[i]
        lx, ly = chain.com[i, 0], chain.com[i, 1]
        rx, ry = c * lx - s * ly, s * lx + c * ly  # c_i - p_i
        m = chain.mass[i]
        f[i, 0], f[i, 1] = m * (ax - w * w * rx), m * (ay - w * w * ry)
        f[i, 2], f[i, 3] = rx, ry
        data.p[i, 0], data.p[i, 1] = px, py
    fx = fy = nz = 0.0
    mC = hx = hy = B = 0.0  # the composite of links > j about p_(j+1), then about p_j
    ex = ey = 0.0  # p_(j+1) - p_j
    for j in range(n - 1, -1, -1):
        Fx, Fy, rx, ry = f[j, 0], f[j, 1], f[j, 2], f[j, 3]
        nz += rx * Fy - ry * Fx + ex * fy - ey * fx
        fx, fy = fx + Fx, fy + Fy
        data.tau[j] = nz
        m = chain.mass[j]
        B += 2.0 * (ex * hx + ey * hy) + mC * (ex * ex + ey * ey) + m * (rx * rx + ry * ry) + chain.inertia[j, 2, 2]
        hx, hy = hx + mC * ex + m * rx, hy + mC * ey + m * ry
        mC += m
        pxj, pyj = data.p[j, 0], data.p[j, 1]
        for i in range(j + 1):
            mij = B + (pxj - data.p[i, 0]) * hx + (pyj - data.p[i, 1]) * hy
            data.M[i, j] = mij
            data.M[j, i] = mij
        if j > 0:
            ex, ey = pxj - data.p[j - 1, 0], pyj - data.p[j - 1, 1]


@kernel
def dynamics_terms(chain, data, q, qd):
    """The terms of Eq. (2.1) at (q, qd): data.M = M(q) and data.tau = C(q, qd) qd + G(q), in two sweeps.

    ``forward_dynamics`` and ``rk4_step`` take ``planar_dynamics_terms`` instead for a planar chain
    (``chain.planar``), choosing once per call: a branch inside each stage costs 15 % with reference counting.

    forward_kinematics (without the end-effector), link_inertias, rnea at qdd = 0 and crba fused: one
    sweep from the base computes each frame, inertia and link force, one from the tip accumulates the
    composite inertias (for M) and the forces (for the torques). Writes data.z, s, Io, f (not the frames R, p, c).
    """
    n = chain.n
    g = chain.gravity
    R, p = IDENTITY, ZERO
    w, v, al, a = ZERO, ZERO, ZERO, (-g[0], -g[1], -g[2])
    for i in range(n):
        R, p, z = next_frame(chain, i, R, p, q[i])
        s = cross(p, z)
        mass, com, Ic = link_of(chain, i)
        _, I = link_inertia(R, p, mass, com, Ic)
        w, v, al, a = motion_step(w, v, al, a, z, s, qd[i], 0.0)
        fn, ff = link_force(I, w, v, al, a)
        put3(data.z, i, z)
        put3(data.s, i, s)
        put10(data.Io, i, I)
        put6(data.f, i, fn, ff)
    composite, Fn, Ff = NO_INERTIA, ZERO, ZERO
    for j in range(n - 1, -1, -1):
        z, s = row3(data.z, j), row3(data.s, j)
        Fn = add(Fn, (data.f[j, 0], data.f[j, 1], data.f[j, 2]))
        Ff = add(Ff, (data.f[j, 3], data.f[j, 4], data.f[j, 5]))
        data.tau[j] = dot(z, Fn) + dot(s, Ff)
        composite = add_inertia(composite, inertia10(data.Io, j))
        Cn, Cf = inertia_times(composite, z, s)
        for i in range(j + 1):
            mij = dot(row3(data.z, i), Cn) + dot(row3(data.s, i), Cf)
            data.M[i, j] = mij
            data.M[j, i] = mij


@kernel
def cholesky(A, L, Li, n):
    """L L^T = A (n, n) symmetric positive definite, into the lower triangle of L (L may be A); Li = 1 / diag(L)."""
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        d = math.sqrt(d)
        L[j, j] = d
        r = 1.0 / d
        Li[j] = r
        for i in range(j + 1, n):
            x = A[i, j]
            for k in range(j):
                x -= L[i, k] * L[j, k]
            L[i, j] = x * r


@kernel
def cholesky_solve(L, Li, b, n):
    """b <- (L L^T)^-1 b in place, L the lower Cholesky factor and Li = 1 / diag(L) (``cholesky``)."""
    for i in range(n):
        x = b[i]
        for k in range(i):
            x -= L[i, k] * b[k]
        b[i] = x * Li[i]
    for i in range(n - 1, -1, -1):
        x = b[i]
        for k in range(i + 1, n):
            x -= L[k, i] * b[k]
        b[i] = x * Li[i]


@leaf
def _sign(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@kernel
def friction(q, qd, params, out):
    """D_i = d0_i (q_i - q_i(0)) + d1_i qd_i + (d2_i + d3_i exp(-d4_i ||qd||^2)) sign(qd_i), Eq. (2.3).

    ``params`` = (d, q_init): d (5, n) the constants per joint (``chain.friction_coefficients``), q_init
    q(0). sign(0) = 0 (docs/interpretation.md). With one set of constants it is ``dynamics.friction_terms``.
    """
    d, q_init = params
    nrm = 0.0
    for i in range(q.shape[0]):
        nrm += qd[i] * qd[i]
    d4, ex = 0.0, 1.0
    for i in range(q.shape[0]):
        if d[4, i] != d4:  # one exp while the joints share d4
            d4, ex = d[4, i], math.exp(-d[4, i] * nrm)
        out[i] = d[0, i] * (q[i] - q_init[i]) + d[1, i] * qd[i] + (d[2, i] + d[3, i] * ex) * _sign(qd[i])


@kernel
def forward_dynamics(chain, data, q, qd, tau, fric, params, qdd):
    """qdd = M^-1 (tau - C qd - G - D) at (q, qd) under the torque tau, Eq. (2.1), into ``qdd``.

    D = fric(q, qd, params, out) is the friction callback (``friction`` for Eq. (2.3)). CRBA for M,
    RNEA at qdd = 0 for C qd + G, a Cholesky solve; data.M and data.L hold M and its factor.
    """
    if chain.planar:
        planar_dynamics_terms(chain, data, q, qd)
    else:
        dynamics_terms(chain, data, q, qd)
    fric(q, qd, params, data.D)
    solve_accelerations(data.M, data.L, data.Li, tau, data.tau, data.D, qdd, chain.n)


@kernel
def solve_accelerations(M, L, Li, tau, bias, D, qdd, n):
    """qdd = M^-1 (tau - bias - D) by Cholesky (into L, Li)."""
    for i in range(n):
        qdd[i] = tau[i] - bias[i] - D[i]
    cholesky(M, L, Li, n)
    cholesky_solve(L, Li, qdd, n)


@kernel
def rk4_step(chain, data, q, qd, tau, h, fric, params):
    """One classical RK4 step of the plant (2.1) under a constant torque tau (zero-order hold); q, qd in place.

    The stages are those of ``dynamics.rk4_step``: forward_dynamics at (q, qd) gives a, at
    (q + h/2 qd, qd + h/2 a) b, at (q + h/2 (qd + h/2 a), qd + h/2 b) c, and so on; data.qs, data.vs
    hold the stage's state, data.qdd its acceleration, data.dq, data.dv the weighted sums (1, 2, 2, 1).
    A planar chain (``chain.planar``) takes ``planar_dynamics_terms`` for M and C qd + G.
    """
    if chain.planar:
        rk4_stages(chain, data, q, qd, tau, h, fric, params, planar_dynamics_terms)
    else:
        rk4_stages(chain, data, q, qd, tau, h, fric, params, dynamics_terms)


@kernel
def rk4_stages(chain, data, q, qd, tau, h, fric, params, terms):
    """``rk4_step`` with ``terms(chain, data, q, qd)`` for data.M and data.tau = C qd + G."""
    n = chain.n
    qs, vs, qdd, dq, dv = data.qs, data.vs, data.qdd, data.dq, data.dv
    for i in range(n):
        qs[i], vs[i], dq[i], dv[i] = q[i], qd[i], 0.0, 0.0
    for st in range(4):  # forward_dynamics, written out: as a kernel call here it costs ~20% (numba refcounts data)
        terms(chain, data, qs, vs)
        fric(qs, vs, params, data.D)
        solve_accelerations(data.M, data.L, data.Li, tau, data.tau, data.D, qdd, n)
        w = 1.0 if st == 0 or st == 3 else 2.0
        c = 0.5 * h if st < 2 else h  # to the next stage
        for i in range(n):
            dq[i] += w * vs[i]
            dv[i] += w * qdd[i]
            if st < 3:
                qs[i] = q[i] + c * vs[i]
                vs[i] = qd[i] + c * qdd[i]
    w = h / 6.0
    for i in range(n):
        q[i] += w * dq[i]
        qd[i] += w * dv[i]


# ---------------------------------------------------------------------------------------------
# Entries: compiled functions that Python calls (results in the ChainData record).


@entry
def kinematics_into(chain, data, q, qd):
    """Frames, data.J, data.a_ee = J-dot qd and data.dJ = dJ/dq of the end-effector at (q, qd)."""
    forward_kinematics(chain, data, q)
    frame_jacobian(chain, data)
    frame_bias_acceleration(chain, data, qd)
    kinematic_hessian(chain, data)


@entry
def rnea_into(chain, data, q, qd, qdd, gravity):
    """data.tau = M qdd + C qd + gravity * G at (q, qd, qdd), Eq. (2.1)."""
    forward_kinematics(chain, data, q)
    link_inertias(chain, data)
    rnea(chain, data, qd, qdd, gravity)


@entry
def crba_into(chain, data, q):
    """data.M = M(q) and data.L its Cholesky factor."""
    forward_kinematics(chain, data, q)
    link_inertias(chain, data)
    crba(chain, data)
    cholesky(data.M, data.L, data.Li, chain.n)


@entry
def forward_dynamics_into(chain, data, q, qd, tau, d, q_init, qdd):
    """qdd of Eq. (2.1) with the friction (2.3) of constants d (5, n) and q(0) = q_init."""
    forward_dynamics(chain, data, q, qd, tau, friction, (d, q_init), qdd)


@entry
def friction_into(q, qd, d, q_init, out):
    """D of Eq. (2.3) with the constants d (5, n) and q(0) = q_init, into ``out``."""
    friction(q, qd, (d, q_init), out)


@entry
def rk4_step_into(chain, data, q, qd, tau, d, q_init, h):
    """One RK4 step of (2.1) with the friction (2.3) of constants d (5, n); q, qd updated in place."""
    rk4_step(chain, data, q, qd, tau, h, friction, (d, q_init))


# ---------------------------------------------------------------------------------------------
# Allocating API: what users and tests call.


def _state(chain: Chain, *vectors):
    return [np.ascontiguousarray(v, dtype=float).reshape(chain.n) for v in vectors]


def frames(chain: Chain, q) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(R (n, 3, 3), p (n, 3), ee_R (3, 3), ee_p (3,)): every joint frame and the end-effector frame at q."""
    data = chain_data(chain)
    (q,) = _state(chain, q)
    kinematics_into(chain, data, q, np.zeros(chain.n))
    return data.R, data.p, data.ee_R, data.ee_p


def jacobians(chain: Chain, q, qd) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(J (6, n), J-dot qd (6,), dJ/dq (6, n, n)) of the end-effector, base-aligned, linear rows first."""
    data = chain_data(chain)
    q, qd = _state(chain, q, qd)
    kinematics_into(chain, data, q, qd)
    return data.J, data.a_ee, data.dJ


def inverse_dynamics(chain: Chain, q, qd, qdd, gravity: bool = True) -> np.ndarray:
    """tau = M qdd + C qd + G (without friction), Eq. (2.1). Returns (n,) in N m."""
    data = chain_data(chain)
    q, qd, qdd = _state(chain, q, qd, qdd)
    rnea_into(chain, data, q, qd, qdd, 1.0 if gravity else 0.0)
    return data.tau


def mass_matrix(chain: Chain, q) -> np.ndarray:
    """M(q) of Eq. (2.1) by CRBA. Returns (n, n) in kg m^2."""
    data = chain_data(chain)
    (q,) = _state(chain, q)
    crba_into(chain, data, q)
    return data.M


def gravity_torque(chain: Chain, q) -> np.ndarray:
    """G(q) of Eq. (2.1). Returns (n,) in N m."""
    return inverse_dynamics(chain, q, np.zeros(chain.n), np.zeros(chain.n))


def coriolis_times_qd(chain: Chain, q, qd) -> np.ndarray:
    """C(q, qd) qd of Eq. (2.1). Returns (n,) in N m."""
    return inverse_dynamics(chain, q, qd, np.zeros(chain.n), gravity=False)


def accelerations(chain: Chain, q, qd, tau, d=None, q_init=None) -> np.ndarray:
    """qdd of Eq. (2.1) under tau with friction (2.3): d (5,) or (5, n), default none; q(0) default q. Returns (n,)."""
    data = chain_data(chain)
    q, qd, tau = _state(chain, q, qd, tau)
    (q_init,) = _state(chain, q if q_init is None else q_init)
    d = friction_coefficients(np.zeros(5) if d is None else d, chain.n)
    qdd = np.zeros(chain.n)
    forward_dynamics_into(chain, data, q, qd, tau, d, q_init, qdd)
    return qdd


def friction_torque(q, qd, d, q_init) -> np.ndarray:
    """D(q, qd) of Eq. (2.3): d (5,) or (5, n) the constants, q_init q(0). Returns (n,) in N m."""
    q, qd, q_init = (np.ascontiguousarray(v, dtype=float) for v in (q, qd, q_init))
    out = np.zeros(q.shape[0])
    friction_into(q, qd, friction_coefficients(d, q.shape[0]), q_init, out)
    return out
