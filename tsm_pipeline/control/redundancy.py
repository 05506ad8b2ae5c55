"""Redundancy resolution with the estimated kinematics, shared by the task-space baselines of issue 11.

For the planar 3R arm with tail sums (Sx, Sy) of the estimated link lengths X_hat (``model.kinematics``):

    J_hat = [[-Sy0, -Sy1, -Sy2], [Sx0, Sx1, Sx2]]                    Jacobian of f_e (2.5), rows 1-2 of J (2.10)
    J_hat# = J_hat^T (J_hat J_hat^T + mu^2 I)^-1                    mu = 0: Moore-Penrose (exact);
                                                                    mu > 0: damped least squares
    P = I - J_hat# J_hat                                            null-space projector (symmetric)
    J_hat-dot(q, u) w = -(sum_kl Sx[max(k, l)] u_l w_k, sum_kl Sy[max(k, l)] u_l w_k)

(d j[:, k]/d q_l = (-Sx[max(k, l)], -Sy[max(k, l)]), ``model.kinematics``), and the estimated
rigid-body model M_hat a + C_hat(q, u) w + G_hat of Eqs (4.2)-(4.4) in the regressor parameters
Y_hat. A pseudo-inverse is carried as ``(j0, j1, B)``: the two rows of J_hat and the unique
entries (00, 01, 11) of B = (J_hat J_hat^T + mu^2 I)^-1, so J_hat# y = J_hat^T B y.
"""

from __future__ import annotations

from ..model.dynamics import coriolis_times, gravity_entries, mass_entries, trig3
from ..model.jit import kernel, leaf


@kernel
def pseudo_inverse(tails, mu2):
    """(j0, j1, B) of J_hat# = J_hat^T (J_hat J_hat^T + mu2 I)^-1 from the tail sums of X_hat (module docstring).

    J_hat = d f_e/dq of (2.5) with X_hat, the end-effector rows of J in (2.10); P = I - J_hat# J_hat
    is applied by ``null_project``.
    """
    Sx, Sy = tails
    j0 = (-Sy[0], -Sy[1], -Sy[2])
    j1 = (Sx[0], Sx[1], Sx[2])
    a00 = j0[0] * j0[0] + j0[1] * j0[1] + j0[2] * j0[2] + mu2
    a01 = j0[0] * j1[0] + j0[1] * j1[1] + j0[2] * j1[2]
    a11 = j1[0] * j1[0] + j1[1] * j1[1] + j1[2] * j1[2] + mu2
    det = a00 * a11 - a01 * a01
    return j0, j1, (a11 / det, -a01 / det, a00 / det)


@leaf
def jacobian_times(pinv, u):
    """J_hat u (a 2-tuple) for a joint vector u."""
    j0, j1, _ = pinv
    return j0[0] * u[0] + j0[1] * u[1] + j0[2] * u[2], j1[0] * u[0] + j1[1] * u[1] + j1[2] * u[2]


@leaf
def transpose_times(pinv, f):
    """J_hat^T f (a 3-tuple) for a task vector f (2-tuple)."""
    j0, j1, _ = pinv
    return j0[0] * f[0] + j1[0] * f[1], j0[1] * f[0] + j1[1] * f[1], j0[2] * f[0] + j1[2] * f[1]


@leaf
def pinv_times(pinv, y):
    """J_hat# y = J_hat^T B y (a 3-tuple) for a task vector y (2-tuple)."""
    B = pinv[2]
    return transpose_times(pinv, (B[0] * y[0] + B[1] * y[1], B[1] * y[0] + B[2] * y[1]))


@leaf
def null_project(pinv, xi):
    """P xi = xi - J_hat# (J_hat xi), the part of the joint vector xi that J_hat does not see."""
    r = pinv_times(pinv, jacobian_times(pinv, xi))
    return xi[0] - r[0], xi[1] - r[1], xi[2] - r[2]


@leaf
def jacobian_rate_times(tails, u, w):
    """J_hat-dot(q, u) w: the rate of J_hat along the joint velocity u, applied to w (module docstring)."""
    Sx, Sy = tails
    # sum_kl S[max(k, l)] u_l w_k = S0 u0 w0 + S1 (u0 w1 + u1 w0 + u1 w1) + S2 (everything with index 2)
    c0 = u[0] * w[0]
    c1 = u[0] * w[1] + u[1] * w[0] + u[1] * w[1]
    c2 = (u[0] + u[1] + u[2]) * (w[0] + w[1] + w[2]) - c0 - c1
    return -(Sx[0] * c0 + Sx[1] * c1 + Sx[2] * c2), -(Sy[0] * c0 + Sy[1] * c1 + Sy[2] * c2)


@leaf
def model_torque(q, u, w, a, Y):
    """M_hat(q) a + C_hat(q, u) w + G_hat(q) in the regressor parameters Y, Eqs (4.2)-(4.4), Christoffel C."""
    c1, s1, c2, s2, c3, s3, c12, s12, c23, s23, c123, s123 = trig3(q[0], q[1], q[2])
    m11, m12, m13, m22, m23, m33 = mass_entries(Y, c2, c3, c23)
    h0, h1, h2 = coriolis_times(Y, s2, s3, s23, u[0], u[1], u[2], w[0], w[1], w[2])
    g0, g1, g2 = gravity_entries(Y, c1, c12, c123)
    return (
        m11 * a[0] + m12 * a[1] + m13 * a[2] + h0 + g0,
        m12 * a[0] + m22 * a[1] + m23 * a[2] + h1 + g1,
        m13 * a[0] + m23 * a[1] + m33 * a[2] + h2 + g2,
    )


@leaf
def objective_gradient(q, obj):
    """grad A(q) = c_A K_A (q - q_rest), Eq. (2.9) with K_A diagonal (``obj.cK`` = c_A K_A) [1/rad]."""
    cK, q_rest = obj.cK, obj.q_rest
    return cK[0] * (q[0] - q_rest[0]), cK[1] * (q[1] - q_rest[1]), cK[2] * (q[2] - q_rest[2])
