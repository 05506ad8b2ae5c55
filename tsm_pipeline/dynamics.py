"""Dynamics of the paper's planar 3R arm, Eqs (2.1)-(2.3) and (4.2)-(4.4).

M(q) qdd + C(q, qd) qd + G(q) + D(t, q, qd) = v                                    (2.1)

M and G are the paper's regressor forms in Y = (Y_1, ..., Y_9). The printed ``c_2^3`` in (4.2) is
read as cos(q2 + q3) (NOTES.md). The printed C of (4.3) is garbled (dM/dt - 2C is not skew), so C
is built from the Christoffel symbols of M:

    C_ij = sum_k Gamma_ijk qd_k,  Gamma_ijk = 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i).

M depends on q2 and q3 only, so with M_k = dM/dq_k this gives
    C qd = Mdot qd - 1/2 (qd^T M_i qd)_i,   Mdot = M_2 qd_2 + M_3 qd_3.

Every trigonometric term comes from sin/cos of q1, q2, q3 and angle-sum identities, so the
simulator pays three sincos per plant evaluation.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def trig3(q):
    """(c1, s1, c2, s2, c3, s3, c12, s12, c23, s23, c123, s123) of a 3R arm."""
    c1, s1 = math.cos(q[0]), math.sin(q[0])
    c2, s2 = math.cos(q[1]), math.sin(q[1])
    c3, s3 = math.cos(q[2]), math.sin(q[2])
    c12, s12 = c1 * c2 - s1 * s2, s1 * c2 + c1 * s2
    c23, s23 = c2 * c3 - s2 * s3, s2 * c3 + c2 * s3
    c123, s123 = c12 * c3 - s12 * s3, s12 * c3 + c12 * s3
    return c1, s1, c2, s2, c3, s3, c12, s12, c23, s23, c123, s123


@njit(cache=True)
def mass_entries(Y, c2, c3, c23):
    """Unique entries (M11, M12, M13, M22, M23, M33) of M, Eq. (4.2) with c_2^3 = cos(q2 + q3)."""
    m11 = Y[0] + 2.0 * Y[3] * c2 + Y[4] * c23 + Y[5] * c3
    m12 = Y[1] + Y[3] * c2 + 0.5 * Y[4] * c23 + Y[5] * c3
    m13 = Y[2] + 0.5 * Y[4] * c23 + 0.5 * Y[5] * c3
    m22 = Y[1] + Y[5] * c3
    m23 = Y[2] + 0.5 * Y[5] * c3
    m33 = Y[2]
    return m11, m12, m13, m22, m23, m33


@njit(cache=True)
def mass_partials(Y, s2, s3, s23):
    """Unique entries of dM/dq2 and dM/dq3 (dM/dq1 = 0), from Eq. (4.2)."""
    a11 = -2.0 * Y[3] * s2 - Y[4] * s23
    a12 = -Y[3] * s2 - 0.5 * Y[4] * s23
    a13 = -0.5 * Y[4] * s23
    b11 = -Y[4] * s23 - Y[5] * s3
    b12 = -0.5 * Y[4] * s23 - Y[5] * s3
    b13 = -0.5 * Y[4] * s23 - 0.5 * Y[5] * s3
    b22 = -Y[5] * s3
    b23 = -0.5 * Y[5] * s3
    # dM/dq2 has zero (2,2), (2,3), (3,3) entries; dM/dq3 has zero (3,3).
    return a11, a12, a13, b11, b12, b13, b22, b23


@njit(cache=True)
def gravity_entries(Y, c1, c12, c123):
    """G(q), Eq. (4.4)."""
    g3 = Y[8] * c123
    g2 = Y[7] * c12 + g3
    g1 = Y[6] * c1 + g2
    return g1, g2, g3


@njit(cache=True)
def coriolis_times(Y, s2, s3, s23, qd, w):
    """C(q, qd) w with the Christoffel C (module docstring), for any vector w."""
    a11, a12, a13, b11, b12, b13, b22, b23 = mass_partials(Y, s2, s3, s23)
    # Mdot = M_2 qd2 + M_3 qd3 (symmetric)
    d11 = a11 * qd[1] + b11 * qd[2]
    d12 = a12 * qd[1] + b12 * qd[2]
    d13 = a13 * qd[1] + b13 * qd[2]
    d22 = b22 * qd[2]
    d23 = b23 * qd[2]
    # C_ij = 1/2 (Mdot_ij + (M_j qd)_i - (M_i qd)_j), with M_1 = 0, p = M_2 qd, r = M_3 qd
    p1 = a11 * qd[0] + a12 * qd[1] + a13 * qd[2]
    p3 = a13 * qd[0]
    r1 = b11 * qd[0] + b12 * qd[1] + b13 * qd[2]
    r2 = b12 * qd[0] + b22 * qd[1] + b23 * qd[2]
    c11 = 0.5 * d11
    c12 = 0.5 * (d12 + p1)
    c13 = 0.5 * (d13 + r1)
    c21 = 0.5 * (d12 - p1)
    c22 = 0.5 * d22
    c23 = 0.5 * (d23 + r2 - p3)
    c31 = 0.5 * (d13 - r1)
    c32 = 0.5 * (d23 + p3 - r2)
    return (
        c11 * w[0] + c12 * w[1] + c13 * w[2],
        c21 * w[0] + c22 * w[1] + c23 * w[2],
        c31 * w[0] + c32 * w[1],  # C_33 = 1/2 dM33/dt = 0
    )


@njit(cache=True)
def friction_into(q, qd, q_init, d, D):
    """D = d0 (q - q(0)) + d1 qd + d2 sign(qd) + d3 exp(-d4 ||qd||^2) sign(qd), Eq. (2.3).

    ``d`` = (d0, d1, d2, d3, d4); sign(0) = 0 (NOTES.md).
    """
    n = q.shape[0]
    qd2 = 0.0
    for i in range(n):
        qd2 += qd[i] * qd[i]
    stribeck = d[3] * math.exp(-d[4] * qd2)
    for i in range(n):
        sg = 1.0 if qd[i] > 0.0 else (-1.0 if qd[i] < 0.0 else 0.0)
        D[i] = d[0] * (q[i] - q_init[i]) + d[1] * qd[i] + (d[2] + stribeck) * sg


@njit(cache=True)
def solve_spd3(m11, m12, m13, m22, m23, m33, b0, b1, b2):
    """x = M^-1 b for a symmetric positive definite 3x3 M, by Cholesky."""
    l11 = math.sqrt(m11)
    l21 = m12 / l11
    l31 = m13 / l11
    l22 = math.sqrt(m22 - l21 * l21)
    l32 = (m23 - l31 * l21) / l22
    l33 = math.sqrt(m33 - l31 * l31 - l32 * l32)
    y0 = b0 / l11
    y1 = (b1 - l21 * y0) / l22
    y2 = (b2 - l31 * y0 - l32 * y1) / l33
    x2 = y2 / l33
    x1 = (y1 - l32 * x2) / l22
    x0 = (y0 - l21 * x1 - l31 * x2) / l11
    return x0, x1, x2


@njit(cache=True)
def forward_dynamics_into(q, qd, v, Y, d, q_init, D, qdd):
    """qdd = M^-1 (v - C qd - G - D), Eq. (2.1). ``D`` is scratch (3,)."""
    c1, s1, c2, s2, c3, s3, c12, s12, c23, s23, c123, s123 = trig3(q)
    m11, m12, m13, m22, m23, m33 = mass_entries(Y, c2, c3, c23)
    h1, h2, h3 = coriolis_times(Y, s2, s3, s23, qd, qd)
    g1, g2, g3 = gravity_entries(Y, c1, c12, c123)
    friction_into(q, qd, q_init, d, D)
    a0, a1, a2 = solve_spd3(
        m11, m12, m13, m22, m23, m33,
        v[0] - h1 - g1 - D[0], v[1] - h2 - g2 - D[1], v[2] - h3 - g3 - D[2],
    )
    qdd[0] = a0
    qdd[1] = a1
    qdd[2] = a2


@njit(cache=True)
def rk4_step_into(q, qd, v, Y, d, q_init, h, ws):
    """One classical RK4 step of the plant under a constant torque v (zero-order hold).

    ``ws`` is a (12, 3) scratch array; q and qd are advanced in place.
    """
    q1, qd1, a1, q2, qd2, a2, q3, qd3, a3, a4, D, _ = (
        ws[0], ws[1], ws[2], ws[3], ws[4], ws[5], ws[6], ws[7], ws[8], ws[9], ws[10], ws[11]
    )
    forward_dynamics_into(q, qd, v, Y, d, q_init, D, a1)
    for i in range(3):
        q1[i] = q[i] + 0.5 * h * qd[i]
        qd1[i] = qd[i] + 0.5 * h * a1[i]
    forward_dynamics_into(q1, qd1, v, Y, d, q_init, D, a2)
    for i in range(3):
        q2[i] = q[i] + 0.5 * h * qd1[i]
        qd2[i] = qd[i] + 0.5 * h * a2[i]
    forward_dynamics_into(q2, qd2, v, Y, d, q_init, D, a3)
    for i in range(3):
        q3[i] = q[i] + h * qd2[i]
        qd3[i] = qd[i] + h * a3[i]
    forward_dynamics_into(q3, qd3, v, Y, d, q_init, D, a4)
    for i in range(3):
        q[i] += h / 6.0 * (qd[i] + 2.0 * qd1[i] + 2.0 * qd2[i] + qd3[i])
        qd[i] += h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i])


# ---------------------------------------------------------------------------------------------
# Allocating API.


def mass_matrix(q: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Inertia matrix M(q), Eq. (4.2). Returns (3, 3) in kg m^2."""
    t = trig3(np.asarray(q, float))
    m11, m12, m13, m22, m23, m33 = mass_entries(np.asarray(Y, float), t[2], t[4], t[8])
    return np.array([[m11, m12, m13], [m12, m22, m23], [m13, m23, m33]])


def mass_matrix_dq(q: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """dM[:, :, k] = dM/dq_k. Returns (3, 3, 3)."""
    t = trig3(np.asarray(q, float))
    a11, a12, a13, b11, b12, b13, b22, b23 = mass_partials(np.asarray(Y, float), t[3], t[5], t[9])
    dM = np.zeros((3, 3, 3))
    dM[:, :, 1] = [[a11, a12, a13], [a12, 0.0, 0.0], [a13, 0.0, 0.0]]
    dM[:, :, 2] = [[b11, b12, b13], [b12, b22, b23], [b13, b23, 0.0]]
    return dM


def coriolis_matrix(q: np.ndarray, qd: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Christoffel Coriolis matrix C(q, qd) (replaces the garbled Eq. 4.3). Returns (3, 3)."""
    t = trig3(np.asarray(q, float))
    qd = np.asarray(qd, float)
    Yf = np.asarray(Y, float)
    cols = [coriolis_times(Yf, t[3], t[5], t[9], qd, e) for e in np.eye(3)]
    return np.array(cols).T


def gravity(q: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Gravity torque G(q), Eq. (4.4). Returns (3,) in N m."""
    t = trig3(np.asarray(q, float))
    return np.array(gravity_entries(np.asarray(Y, float), t[0], t[6], t[10]))


def friction(q, qd, q_init, d) -> np.ndarray:
    """Friction and disturbance D(q, qd), Eq. (2.3). ``d`` = (d0, d1, d2, d3, d4). Returns (3,)."""
    D = np.empty(3)
    friction_into(np.asarray(q, float), np.asarray(qd, float), np.asarray(q_init, float), np.asarray(d, float), D)
    return D


def forward_dynamics(q, qd, v, Y, d, q_init) -> np.ndarray:
    """Joint accelerations qdd of Eq. (2.1). Returns (3,) in rad/s^2."""
    qdd = np.empty(3)
    forward_dynamics_into(
        np.asarray(q, float), np.asarray(qd, float), np.asarray(v, float), np.asarray(Y, float),
        np.asarray(d, float), np.asarray(q_init, float), np.empty(3), qdd,
    )
    return qdd


def inverse_dynamics(q, qd, qdd, Y, d, q_init) -> np.ndarray:
    """Torque v = M qdd + C qd + G + D that produces qdd, Eq. (2.1). Returns (3,) in N m."""
    q, qd, qdd = (np.asarray(a, float) for a in (q, qd, qdd))
    return mass_matrix(q, Y) @ qdd + coriolis_matrix(q, qd, Y) @ qd + gravity(q, Y) + friction(q, qd, q_init, d)


def regressor_from_physical(
    masses, com, inertias, lengths, g: float = 9.81
) -> np.ndarray:
    """Parameters Y_1..Y_9 of Eqs (4.2), (4.4) from physical link parameters of a planar 3R arm.

    masses m_i [kg], com lc_i [m] (joint i to the centre of mass of link i, along the link),
    inertias I_i [kg m^2] (about the centre of mass, normal to the plane), lengths l_i [m],
    g [m/s^2] acting along -y of the base frame (the arm moves in a vertical plane).
    """
    m1, m2, m3 = masses
    lc1, lc2, lc3 = com
    I1, I2, I3 = inertias
    l1, l2, _ = lengths
    return np.array([
        I1 + I2 + I3 + m1 * lc1**2 + m2 * (l1**2 + lc2**2) + m3 * (l1**2 + l2**2 + lc3**2),
        I2 + I3 + m2 * lc2**2 + m3 * (l2**2 + lc3**2),
        I3 + m3 * lc3**2,
        m2 * l1 * lc2 + m3 * l1 * l2,
        2.0 * m3 * l1 * lc3,
        2.0 * m3 * l2 * lc3,
        g * (m1 * lc1 + (m2 + m3) * l1),
        g * (m2 * lc2 + m3 * l2),
        g * m3 * lc3,
    ])
