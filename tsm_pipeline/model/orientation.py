"""The orientation error of a spatial pose task: the vector part of the error quaternion (docs/interpretation.md,
"Pose tasks: the orientation error").

With R = R(q) the end effector's rotation and R_d(t) the desired one (base frame), the error rotation is
R_e = R R_d^T and Q_e = (eta, eps) its unit quaternion, eta = cos(theta/2) >= 0, eps = sin(theta/2) k for the
rotation of R_e by theta about the unit axis k (0 <= theta <= pi). The task error is

    e_o = 2 eps = 2 sin(theta/2) k,

zero exactly when R = R_d, smooth for theta < pi. R_e turns at the angular velocity Omega = omega - R_e omega_d
(omega = J_omega qd, the angular rows of the frame Jacobian, omega_d the desired angular velocity), so with the
quaternion's kinematics d eps/dt = (1/2)(eta I - S(eps)) Omega (S(a) b = a x b):

    de_o/dt = E Omega,  E = eta I - S(eps),  de_o/dq = E J_omega,
    d2e_o/dt2 = E J_omega qdd + E (J_omega-dot qd) - a_d,
    a_d = -E-dot Omega + E (Omega x R_e omega_d + R_e omega_d-dot),   E-dot = eta-dot I - S(eps-dot),
    eta-dot = -(1/2) eps . Omega,  eps-dot = (1/2) E Omega.

E has singular values 1, 1 and eta: it is singular at theta = pi (eta = 0), where the choice eta >= 0 also flips
the sign of eps (e_o jumps from 2k to -2k): the error's domain is theta < pi. The kernels take rotations as
9-tuples in row-major order and vectors as 3-tuples; ``error_quaternion`` and ``error_rates`` are compiled once
and called (leaves), so the loops of the other task spaces do not carry them.
"""

from __future__ import annotations

import math

from .jit import kernel, leaf
from .spatial import add, axpy, cross, dot, mat_mul, mat_vec, sub


@kernel
def transpose(R):
    """R^T of a 9-tuple rotation."""
    return (R[0], R[3], R[6], R[1], R[4], R[7], R[2], R[5], R[8])


@kernel
def quaternion(R):
    """(eta, eps) of the rotation R with eta >= 0 (Shepperd's choice of the largest of 1 + tr R, 1 + 2 R_ii - tr R,
    so no division by a small number)."""
    tr = R[0] + R[4] + R[8]
    if tr >= R[0] and tr >= R[4] and tr >= R[8]:
        w = 0.5 * math.sqrt(1.0 + tr)
        f = 0.25 / w
        q = (w, (R[7] - R[5]) * f, (R[2] - R[6]) * f, (R[3] - R[1]) * f)
    elif R[0] >= R[4] and R[0] >= R[8]:
        x = 0.5 * math.sqrt(1.0 + R[0] - R[4] - R[8])
        f = 0.25 / x
        q = ((R[7] - R[5]) * f, x, (R[1] + R[3]) * f, (R[2] + R[6]) * f)
    elif R[4] >= R[8]:
        y = 0.5 * math.sqrt(1.0 - R[0] + R[4] - R[8])
        f = 0.25 / y
        q = ((R[2] - R[6]) * f, (R[1] + R[3]) * f, y, (R[5] + R[7]) * f)
    else:
        z = 0.5 * math.sqrt(1.0 - R[0] - R[4] + R[8])
        f = 0.25 / z
        q = ((R[3] - R[1]) * f, (R[2] + R[6]) * f, (R[5] + R[7]) * f, z)
    if q[0] < 0.0:
        return -q[0], (-q[1], -q[2], -q[3])
    return q[0], (q[1], q[2], q[3])


@leaf
def error_quaternion(R, R_d):
    """(R_e, eta, eps): R_e = R R_d^T and its quaternion (eta >= 0), so that e_o = 2 eps (module docstring)."""
    R_e = mat_mul(R, transpose(R_d))
    eta, eps = quaternion(R_e)
    return R_e, eta, eps


@kernel
def error_map(eta, eps, v):
    """E v = eta v - eps x v, E = eta I - S(eps) (module docstring)."""
    return sub((eta * v[0], eta * v[1], eta * v[2]), cross(eps, v))


@kernel
def error_map_transposed(eta, eps, v):
    """E^T v = eta v + eps x v (S(eps)^T = -S(eps))."""
    return add((eta * v[0], eta * v[1], eta * v[2]), cross(eps, v))


@leaf
def error_rates(R_e, eta, eps, omega, omega_d, omega_d_dot):
    """(de_o/dt, E R_e omega_d, a_d) of e_o = 2 eps at the angular velocity omega (module docstring).

    de_o/dt = E (omega - R_e omega_d): E J_omega qd minus the second, the desired rate in the error's coordinates;
    a_d is the part of d2e_o/dt2 that neither qdd nor J_omega-dot qd makes (the pose task's p_d'').
    """
    w_d = mat_vec(R_e, omega_d)
    Om = sub(omega, w_d)
    rate = error_map(eta, eps, Om)
    eta_dot = -0.5 * dot(eps, Om)
    eps_dot = (0.5 * rate[0], 0.5 * rate[1], 0.5 * rate[2])
    E_dot_Om = sub((eta_dot * Om[0], eta_dot * Om[1], eta_dot * Om[2]), cross(eps_dot, Om))
    drive = error_map(eta, eps, add(cross(Om, w_d), mat_vec(R_e, omega_d_dot)))
    return rate, error_map(eta, eps, w_d), axpy(drive, -1.0, E_dot_Om)
