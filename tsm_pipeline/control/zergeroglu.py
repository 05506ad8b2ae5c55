"""The robust baseline of Zergeroglu et al. / Ozbay et al., Eqs (4.1), (4.5).

    qd_r = j# (pd_dot - alpha e^e) + nu k_N (I - j# j) dA/dq,  r = rho (qd_r - qd)
    v    = Theta Y_hat + K r - j^T e^e + v_R,   v_R = r Delta^2 / (||r|| Delta + eps)
    Theta Y_hat = M_hat d/dt(qd_r) + C_hat(q, qd) qd_r + G_hat + d0_hat (q - q(0)) + d1_hat qd

with j# = j^T (j j^T)^-1. Defaults rho = +1 and nu = -1 follow Zergeroglu et al. (r = qd_r - qd,
descending A); the paper prints r = qd - j#(...) - (I - j# j) 10 dA/dq, i.e. rho = -1 and nu = +1
(docs/interpretation.md), available as the "as printed" options. d/dt(qd_r) is exact (analytic):

    d/dt j# = jd^T P + j^T Pd,  P = (j j^T)^-1,  Pd = -P (jd j^T + j jd^T) P,  jd = dj/dt.

The robust term v_R is a smoothed Delta r/||r||. ``robust_term: implicit`` replaces it by the implicit
Euler step of v_R in Delta Sgn(r) (Acary & Brogliato 2010): M r' = -v_R + ..., so with the nominal
r_(k+1) = r_k - h b_R v_R + ... and b_R = Lambda_max >= ||M^-1||_F (2.13) (no direction overshoots
inside the layer), v_R = Delta r / max(||r||, h b_R Delta) (``tsm.implicit_unit_scale``).

On the generic serial core (``serial_law``, any n) the same law on arrays, for a position task of m rows (the
planar (x, y), m = 2: the closed-form 2 x 2 P and Pd above; the spatial (x, y, z), m = 3: P by LU, its products
with vectors, chosen when the loop is compiled): j and dj/dq of the chain of the controller's kinematics,
M_hat d/dt(qd_r) + C_hat(q, qd) qd_r + G_hat by the RNEA of the model chain. The RNEA gives C(q, u) u only; the
Christoffel C(q, qd) w is the symmetric bilinear form B(qd, w) whose B(u, u) = C(q, u) u (its symbols are symmetric
in the two velocity indices), so by polarisation
M a + C(q, qd) w + G = RNEA(q, (qd + w)/2, a) - RNEA(q, (qd - w)/2, 0) without gravity in the second: two sweeps.
"""

from __future__ import annotations

import math

from numba.extending import overload

from ..model.dynamics import coriolis_times, gravity_entries, mass_entries, trig3
from ..model.extended import _dimension
from ..model.jit import kernel, leaf
from ..model.kinematics import tail_sums
from ..model.serial import chain_kinematics, forward_kinematics, link_inertias, rnea
from ..model.small_linalg import lu_factor, lu_solve
from ..model.vec3 import ZERO3
from .tsm import implicit_unit_scale


@leaf
def _row_rate(S, qd):
    """-(sum_l S[max(k, l)] qd_l)_k: with S = Sx (Sy) the time derivative of j's first (second) row."""
    return (
        0.0 - S[0] * qd[0] - S[1] * qd[1] - S[2] * qd[2],
        0.0 - S[1] * qd[0] - S[1] * qd[1] - S[2] * qd[2],
        0.0 - S[2] * qd[0] - S[2] * qd[1] - S[2] * qd[2],
    )


@leaf
def _reference_entry(j0k, j1k, jd0k, jd1k, g, gd, P, Pd, x, xd, sums, kn):
    """Entry k of qd_r and of its time derivative, from column k of j, jd and the 2x2 P, Pd.

    j#[k, :] = j[:, k]^T P and d/dt j#[k, :] = jd[:, k]^T P + j[:, k]^T Pd (module docstring);
    ``sums`` = (j g, jd g, j gd) with g = dA/dq and gd = d/dt dA/dq.
    """
    jp0, jp1 = j0k * P[0] + j1k * P[1], j0k * P[1] + j1k * P[2]
    jpd0 = jd0k * P[0] + jd1k * P[1] + j0k * Pd[0] + j1k * Pd[1]
    jpd1 = jd0k * P[1] + jd1k * P[2] + j0k * Pd[1] + j1k * Pd[2]
    jg0, jg1, jdg0, jdg1, jgd0, jgd1 = sums
    # qd_r = j# x + nu k (g - j# j g)
    qr = jp0 * x[0] + jp1 * x[1] + kn * (g - jp0 * jg0 - jp1 * jg1)
    # d/dt qd_r = j#' x + j# x' + nu k (gd - j#' j g - j# jd g - j# j gd)
    ar = (
        jpd0 * x[0] + jpd1 * x[1] + jp0 * xd[0] + jp1 * xd[1]
        + kn * (gd - jpd0 * jg0 - jpd1 * jg1 - jp0 * (jdg0 + jgd0) - jp1 * (jdg1 + jgd1))
    )
    return qr, ar


@kernel
def reference_motion(q, qd, tails, pt, zp, obj):
    """Reference velocity qd_r and its exact time derivative (module docstring), Eq. (4.5).

    ``tails`` are the tail sums of the controller's kinematics at q, ``pt`` = (p_d, p_d', p_d''),
    ``zp`` the Zerg record and ``obj`` the Objective record of A. Returns (qd_r, d/dt qd_r, e^e),
    e^e = f_e(q) - p_d.
    """
    Sx, Sy = tails
    pe, ped, pedd = pt
    j0, j1 = (-Sy[0], -Sy[1], -Sy[2]), (Sx[0], Sx[1], Sx[2])
    jd0, jd1 = _row_rate(Sx, qd), _row_rate(Sy, qd)
    ee0, ee1 = Sx[0] - pe[0], Sy[0] - pe[1]
    eed0 = j0[0] * qd[0] + j0[1] * qd[1] + j0[2] * qd[2] - ped[0]
    eed1 = j1[0] * qd[0] + j1[1] * qd[1] + j1[2] * qd[2] - ped[1]
    # P = (j j^T)^-1 and Pd = -P (jd j^T + j jd^T) P, both symmetric 2x2, stored (00, 01, 11)
    A00 = j0[0] * j0[0] + j0[1] * j0[1] + j0[2] * j0[2]
    A01 = j0[0] * j1[0] + j0[1] * j1[1] + j0[2] * j1[2]
    A11 = j1[0] * j1[0] + j1[1] * j1[1] + j1[2] * j1[2]
    B00 = 2.0 * jd0[0] * j0[0] + 2.0 * jd0[1] * j0[1] + 2.0 * jd0[2] * j0[2]
    B01 = (jd0[0] * j1[0] + j0[0] * jd1[0]) + (jd0[1] * j1[1] + j0[1] * jd1[1]) + (jd0[2] * j1[2] + j0[2] * jd1[2])
    B11 = 2.0 * jd1[0] * j1[0] + 2.0 * jd1[1] * j1[1] + 2.0 * jd1[2] * j1[2]
    det = A00 * A11 - A01 * A01
    P00, P01, P11 = A11 / det, -A01 / det, A00 / det
    # T = B P, Pd = -P T
    T00, T01 = B00 * P00 + B01 * P01, B00 * P01 + B01 * P11
    T10, T11 = B01 * P00 + B11 * P01, B01 * P01 + B11 * P11
    P = (P00, P01, P11)
    Pd = (-(P00 * T00 + P01 * T10), -(P00 * T01 + P01 * T11), -(P01 * T01 + P11 * T11))
    # x = pd_dot - alpha e^e and its derivative; g = dA/dq, gd = d/dt dA/dq = H qd
    x = (ped[0] - zp.alpha * ee0, ped[1] - zp.alpha * ee1)
    xd = (pedd[0] - zp.alpha * eed0, pedd[1] - zp.alpha * eed1)
    cK, q_rest = obj.cK, obj.q_rest
    g = (cK[0] * (q[0] - q_rest[0]), cK[1] * (q[1] - q_rest[1]), cK[2] * (q[2] - q_rest[2]))
    gd = (cK[0] * qd[0], cK[1] * qd[1], cK[2] * qd[2])
    sums = (
        j0[0] * g[0] + j0[1] * g[1] + j0[2] * g[2], j1[0] * g[0] + j1[1] * g[1] + j1[2] * g[2],
        jd0[0] * g[0] + jd0[1] * g[1] + jd0[2] * g[2], jd1[0] * g[0] + jd1[1] * g[1] + jd1[2] * g[2],
        j0[0] * gd[0] + j0[1] * gd[1] + j0[2] * gd[2], j1[0] * gd[0] + j1[1] * gd[1] + j1[2] * gd[2],
    )
    kn = zp.null_sign * zp.k_null
    qr0, ar0 = _reference_entry(j0[0], j1[0], jd0[0], jd1[0], g[0], gd[0], P, Pd, x, xd, sums, kn)
    qr1, ar1 = _reference_entry(j0[1], j1[1], jd0[1], jd1[1], g[1], gd[1], P, Pd, x, xd, sums, kn)
    qr2, ar2 = _reference_entry(j0[2], j1[2], jd0[2], jd1[2], g[2], gd[2], P, Pd, x, xd, sums, kn)
    return (qr0, qr1, qr2), (ar0, ar1, ar2), (ee0, ee1)


@kernel
def robust_scale(nr, zp):
    """The scalar k with v_R = k r of the robust term of Eq. (4.5), ``nr`` = ||r||, ``zp`` the Zerg record.

    v_R = r Delta^2 / (||r|| Delta + eps_R) (4.5); implicit: v_R in Delta Sgn(r) by implicit Euler, the boundary
    layer of (3.23) with eps = h b_R Delta (-k of ``tsm.implicit_unit_scale``).
    """
    if zp.implicit:
        return -implicit_unit_scale(nr, zp.Delta, zp.hb)
    return zp.Delta * zp.Delta / (nr * zp.Delta + zp.eps_R)


@kernel
def zergeroglu_law(q, qd, tails, pt, zp, m):
    """Torque of Eq. (4.5) at positions q and velocities qd (3-tuples).

    ``tails`` are the tail sums of the controller's kinematics (``zp.X_model``) at q, ``pt`` =
    (p_d, p_d', p_d''), ``zp`` and ``m`` the Zerg and Model records. Returns (v, r, e^e): the
    torque, the filtered error r and the end-effector error the controller computes.
    """
    qr, ar, ee = reference_motion(q, qd, tails, pt, zp, m.objective)
    Sx, Sy = tails
    r = (zp.r_sign * (qr[0] - qd[0]), zp.r_sign * (qr[1] - qd[1]), zp.r_sign * (qr[2] - qd[2]))
    # Theta Y_hat = M_hat qdd_r + C_hat(q, qd) qd_r + G_hat + d0_hat (q - q(0)) + d1_hat qd, Eq. (4.1)
    Yh = zp.Y_hat
    c1, s1, c2, s2, c3, s3, c12, s12, c23, s23, c123, s123 = trig3(q[0], q[1], q[2])
    m11, m12, m13, m22, m23, m33 = mass_entries(Yh, c2, c3, c23)
    h0, h1, h2 = coriolis_times(Yh, s2, s3, s23, qd[0], qd[1], qd[2], qr[0], qr[1], qr[2])
    g0, g1, g2 = gravity_entries(Yh, c1, c12, c123)
    th = (
        m11 * ar[0] + m12 * ar[1] + m13 * ar[2] + h0 + g0,
        m12 * ar[0] + m22 * ar[1] + m23 * ar[2] + h1 + g1,
        m13 * ar[0] + m23 * ar[1] + m33 * ar[2] + h2 + g2,
    )
    nr = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    rob = robust_scale(nr, zp)
    q_init = m.q_init
    v = (
        th[0] + Yh[9] * (q[0] - q_init[0]) + Yh[10] * qd[0] + zp.K * r[0] - (-Sy[0] * ee[0] + Sx[0] * ee[1])
        + rob * r[0],
        th[1] + Yh[9] * (q[1] - q_init[1]) + Yh[10] * qd[1] + zp.K * r[1] - (-Sy[1] * ee[0] + Sx[1] * ee[1])
        + rob * r[1],
        th[2] + Yh[9] * (q[2] - q_init[2]) + Yh[10] * qd[2] + zp.K * r[2] - (-Sy[2] * ee[0] + Sx[2] * ee[1])
        + rob * r[2],
    )
    return v, r, ee


@kernel
def zergeroglu_controller(trig, q, qd, pt, m, zp):
    """The baseline at one instant: tail sums of its kinematics ``zp.X_model``, then Eq. (4.5).

    ``trig`` holds the link-angle cosines and sines of q. Returns (v, r, e^e) of ``zergeroglu_law``.
    """
    return zergeroglu_law(q, qd, tail_sums(trig, zp.X_model), pt, zp, m)


@kernel
def step(trig, seen, pt, state, m, bnd, zp, scratch):
    """The baseline (4.5) as the loop calls every controller (``sim.loop``): on the seen q and qd only.

    It computes its own e^e from q and ``zp.X_model`` (no task-space sensor) and has no internal state.
    Returns (v, 0, (e^e, 0) to record as e_hat, r to record as s).
    """
    v, r, ee = zergeroglu_controller(trig, seen.q, seen.qd, pt, m, zp)
    return v, ZERO3, (ee[0], ee[1], 0.0), r


@kernel
def _jd(dJ, row, k, qd, n):
    """Entry (row, k) of dj/dt = sum_l dj[row, k]/dq_l qd_l."""
    acc = 0.0
    for l in range(n):
        acc += dJ[row, k, l] * qd[l]
    return acc


@kernel
def _serial_law_2(chain_kin, data_kin, task, chain_m, data_m, q, qd, q_init, pt, zp, d, obj, n, v, qr, ar, r, ee):
    """``serial_law`` of the planar position task (m = 2): P and Pd in closed form, symmetric 2 x 2."""
    pe, ped, pedd = pt
    chain_kinematics(chain_kin, data_kin, q, True)
    J, dJ = data_kin.J, data_kin.dJ
    ee0, ee1 = data_kin.ee_p[0] - pe[0], data_kin.ee_p[1] - pe[1]
    # j qd, A = j j^T, B = jd j^T + j jd^T, and j g, jd g, j gd with g = dA/dq, gd = d/dt dA/dq
    eed0 = eed1 = A00 = A01 = A11 = B00 = B01 = B11 = 0.0
    jg0 = jg1 = jdg0 = jdg1 = jgd0 = jgd1 = 0.0
    for k in range(n):
        j0, j1 = J[0, k], J[1, k]
        jd0, jd1 = _jd(dJ, 0, k, qd, n), _jd(dJ, 1, k, qd, n)
        g, gd = obj.cK[k] * (q[k] - obj.q_rest[k]), obj.cK[k] * qd[k]
        eed0 += j0 * qd[k]
        eed1 += j1 * qd[k]
        A00 += j0 * j0
        A01 += j0 * j1
        A11 += j1 * j1
        B00 += 2.0 * jd0 * j0
        B01 += jd0 * j1 + j0 * jd1
        B11 += 2.0 * jd1 * j1
        jg0 += j0 * g
        jg1 += j1 * g
        jdg0 += jd0 * g
        jdg1 += jd1 * g
        jgd0 += j0 * gd
        jgd1 += j1 * gd
    eed0 -= ped[0]
    eed1 -= ped[1]
    # P = (j j^T)^-1, Pd = -P B P (symmetric 2x2, stored 00, 01, 11)
    det = A00 * A11 - A01 * A01
    P00, P01, P11 = A11 / det, -A01 / det, A00 / det
    T00, T01 = B00 * P00 + B01 * P01, B00 * P01 + B01 * P11
    T10, T11 = B01 * P00 + B11 * P01, B01 * P01 + B11 * P11
    Pd00, Pd01, Pd11 = -(P00 * T00 + P01 * T10), -(P00 * T01 + P01 * T11), -(P01 * T01 + P11 * T11)
    x0, x1 = ped[0] - zp.alpha * ee0, ped[1] - zp.alpha * ee1
    xd0, xd1 = pedd[0] - zp.alpha * eed0, pedd[1] - zp.alpha * eed1
    kn = zp.null_sign * zp.k_null
    nr2 = 0.0
    for k in range(n):  # row k of j# = j[:, k]^T P and of d/dt j# = jd[:, k]^T P + j[:, k]^T Pd
        j0, j1 = J[0, k], J[1, k]
        jd0, jd1 = _jd(dJ, 0, k, qd, n), _jd(dJ, 1, k, qd, n)
        g, gd = obj.cK[k] * (q[k] - obj.q_rest[k]), obj.cK[k] * qd[k]
        jp0, jp1 = j0 * P00 + j1 * P01, j0 * P01 + j1 * P11
        jpd0 = jd0 * P00 + jd1 * P01 + j0 * Pd00 + j1 * Pd01
        jpd1 = jd0 * P01 + jd1 * P11 + j0 * Pd01 + j1 * Pd11
        qr[k] = jp0 * x0 + jp1 * x1 + kn * (g - jp0 * jg0 - jp1 * jg1)  # qd_r = j# x + nu k (g - j# j g)
        ar[k] = (jpd0 * x0 + jpd1 * x1 + jp0 * xd0 + jp1 * xd1
                 + kn * (gd - jpd0 * jg0 - jpd1 * jg1 - jp0 * (jdg0 + jgd0) - jp1 * (jdg1 + jgd1)))
        r[k] = zp.r_sign * (qr[k] - qd[k])
        nr2 += r[k] * r[k]
        v[k] = -(j0 * ee0 + j1 * ee1)  # - j^T e^e
    ee[0], ee[1] = ee0, ee1
    _model_terms(chain_m, data_m, q, qd, q_init, zp, d, n, v, qr, ar, r, nr2)


@kernel
def _serial_law_any(chain_kin, data_kin, task, chain_m, data_m, q, qd, q_init, pt, zp, d, obj, n, v, qr, ar, r, ee):
    """``serial_law`` of a position task of any m (the spatial one: m = 3) by LU of j j^T (``model.small_linalg``).

    With c = x - nu k j g and c' = x' - nu k (jd g + j gd), x = p_d' - alpha e^e, (module docstring)
    qd_r = j# c + nu k g and d/dt qd_r = d/dt(j#) c + j# c' + nu k gd, where with y = P c, P = (j j^T)^-1,
    d/dt(j#) c = jd^T y + j^T Pd c = jd^T y - j^T P (jd j^T + j jd^T) y: two solves with one LU,
    d/dt qd_r = jd^T y + j^T P (c' - jd (j^T y) - j (jd^T y)) + nu k gd.
    """
    pe, ped, pedd = pt
    chain_kinematics(chain_kin, data_kin, q, True)
    J, dJ, rows, m = data_kin.J, data_kin.dJ, obj.rows, len(obj.rows)
    jd, G, piv, c, cd = task.D2, task.lu, task.piv, task.y, task.b  # the estimated task's scratch, free for (4.5)
    kn = zp.null_sign * zp.k_null
    for i in range(m):  # jd = dj/dt, G = j j^T, e^e, c and c'
        row = rows[i]
        ee[i] = data_kin.ee_p[row] - pe[row]
        eed = jg = jdg_jgd = 0.0
        for k in range(n):
            jd[i, k] = _jd(dJ, row, k, qd, n)
            g, gd = obj.cK[k] * (q[k] - obj.q_rest[k]), obj.cK[k] * qd[k]
            eed += J[row, k] * qd[k]
            jg += J[row, k] * g
            jdg_jgd += jd[i, k] * g + J[row, k] * gd
        for i2 in range(i + 1):
            acc = 0.0
            for k in range(n):
                acc += J[row, k] * J[rows[i2], k]
            G[i, i2] = acc
            G[i2, i] = acc
        c[i] = ped[row] - zp.alpha * ee[i] - kn * jg
        cd[i] = pedd[row] - zp.alpha * (eed - ped[row]) - kn * jdg_jgd
    lu_factor(G, piv, m)
    lu_solve(G, piv, c, m)  # c <- y = P c
    for k in range(n):  # qr <- j^T y, ar <- jd^T y for now
        w = u = 0.0
        for i in range(m):
            w += J[rows[i], k] * c[i]
            u += jd[i, k] * c[i]
        qr[k], ar[k] = w, u
    for i in range(m):  # cd <- c' - jd (j^T y) - j (jd^T y)
        acc = 0.0
        for k in range(n):
            acc += jd[i, k] * qr[k] + J[rows[i], k] * ar[k]
        cd[i] -= acc
    lu_solve(G, piv, cd, m)  # cd <- P (c' - (jd j^T + j jd^T) y)
    nr2 = 0.0
    for k in range(n):
        g, gd = obj.cK[k] * (q[k] - obj.q_rest[k]), obj.cK[k] * qd[k]
        jpc = jee = 0.0
        for i in range(m):
            jpc += J[rows[i], k] * cd[i]
            jee += J[rows[i], k] * ee[i]
        qr[k] += kn * g
        ar[k] += jpc + kn * gd
        r[k] = zp.r_sign * (qr[k] - qd[k])
        nr2 += r[k] * r[k]
        v[k] = -jee  # - j^T e^e
    _model_terms(chain_m, data_m, q, qd, q_init, zp, d, n, v, qr, ar, r, nr2)


@kernel
def _model_terms(chain_m, data_m, q, qd, q_init, zp, d, n, v, qr, ar, r, nr2):
    """v += Theta Y_hat + K r + v_R (4.5) onto v = -j^T e^e, ``nr2`` = ||r||^2: M_hat ar + C_hat(q, qd) qd_r + G_hat
    by polarisation (module docstring) plus d0_hat (q - q(0)) + d1_hat qd, Eq. (4.1)."""
    nr = math.sqrt(nr2)
    rob = robust_scale(nr, zp)
    forward_kinematics(chain_m, data_m, q)
    link_inertias(chain_m, data_m)
    half, zero = data_m.vs, data_m.qdd  # the RK4 stages' scratch, free during the control step
    for k in range(n):
        half[k], zero[k] = 0.5 * (qd[k] - qr[k]), 0.0
    rnea(chain_m, data_m, half, zero, 0.0)
    for k in range(n):
        v[k] -= data_m.tau[k]
        half[k] = 0.5 * (qd[k] + qr[k])
    rnea(chain_m, data_m, half, ar, 1.0)
    for k in range(n):
        v[k] += (data_m.tau[k] + d[0, k] * (q[k] - q_init[k]) + d[1, k] * qd[k] + zp.K * r[k] + rob * r[k])


def serial_law(chain_kin, data_kin, task, chain_m, data_m, q, qd, q_init, pt, zp, d, obj, n, v, qr, ar, r, ee):
    """Torque v of Eq. (4.5) over n joints on the generic core (module docstring; ``zergeroglu_law``), into ``v``,
    for a position task (``obj.rows`` all linear rows: the planar (x, y) or the spatial (x, y, z)).

    j (the ``obj.rows`` of the frame Jacobian), dj/dq and f_e of ``chain_kin`` (the controller's kinematics, X or
    X_hat) at the seen q; Theta Y_hat = M_hat d/dt(qd_r) + C_hat(q, qd) qd_r + G_hat (4.1) by two RNEA sweeps of
    ``chain_m`` (polarisation, module docstring) plus d0_hat (q - q(0)) + d1_hat qd with ``d`` (5, n) the friction
    constants (rows d0, d1 read). ``task`` a TaskData of m rows whose D2, lu, piv, y, b are scratch (m > 2), ``pt``
    = (p_d, p_d', p_d''), ``zp`` the Zerg record (its Y_hat and X_model are not read), ``obj`` the TaskObjective of
    the task and of A. Writes v (n,), qd_r and d/dt qd_r into ``qr``, ``ar``, the filtered error r into ``r`` and
    the e^e it computes into ``ee[0:m]``. m = 2 takes the closed-form 2 x 2 P and Pd (``_serial_law_2``), any other
    m the LU solves (``_serial_law_any``), chosen when the loop is compiled (``model.extended._dimension``).
    """
    (_serial_law_2 if obj.m == 2 else _serial_law_any)(chain_kin, data_kin, task, chain_m, data_m, q, qd, q_init,
                                                        pt, zp, d, obj, n, v, qr, ar, r, ee)


@overload(serial_law, inline="always")
def _serial_law_typed(chain_kin, data_kin, task, chain_m, data_m, q, qd, q_init, pt, zp, d, obj, n, v, qr, ar, r, ee):
    return _serial_law_2.py_func if _dimension(obj) == 2 else _serial_law_any.py_func


@kernel
def serial_step(run, work, pt):
    """The baseline (4.5) as the generic loop calls every controller (``sim.serial_loop``): on the seen q and qd
    only, with the kinematics of ``run.chain_hat`` (X, or X_hat with ``kinematics: estimated``) and the model of
    ``run.chain_m``; v, r (as s) and its e^e (as e_hat, in work.e) into ``work``; no state (w = 0). ``work.task_hat``
    (which (4.5) does not otherwise use) is its scratch."""
    motion = (pt[0], pt[1], pt[2])  # p_d, p_d', p_d'' of desired_task (the position rows of the task read)
    serial_law(run.chain_hat, work.data_hat, work.task_hat, run.chain_m, work.data, work.q, work.qd, run.q_init,
               motion, run.ctl, run.d, run.objective, run.chain.n, work.v, work.u, work.a, work.s, work.e)
    work.w[0] = work.w[1] = 0.0
