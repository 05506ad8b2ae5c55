"""The extended task of a serial chain on the generic core: planar position task (m = 2), any n >= 3, Eqs (2.8)-(2.10).

The primary task is the end-effector position p_e = f_e(q) in the base x-y plane (the first two linear rows
of ``model.serial``'s frame Jacobian, j (2, n)); its degree of redundancy is r = n - m = n - 2. The extended
task appends r components e^a of the objective's gradient in the null space of j:

- r = 1 (n = 3, the paper's Eq. (2.8)): N(q) is the generalised cross product of the rows of j,
  N_k = det[j; e_k^T], so j N = 0 and, for n = 3, N = j_row0 x j_row1, the closed form of
  ``model.kinematics.null_space``; ``normalized`` divides by ||N|| = sqrt(det(j j^T)). e^a = N . grad A.
- r > 1: the reduced-gradient basis of the null space (docs/interpretation.md, "Redundancy of any degree"):
  j = [j_B | j_R] with j_B the first two columns, Z(q) = [-j_B^-1 j_R; I_r] (n, r), so j Z = 0 and Z has
  rank r wherever det j_B != 0; e^a = Z^T grad A (r components). Its derivative is
  dZ/dq_l = [-j_B^-1 (dj/dq_l) Z; 0] and d2Z/dq_l dq_p = [-j_B^-1 (dj_B/dq_p dZ_B/dq_l + dj_B/dq_l dZ_B/dq_p
  + d2j/dq_l dq_p Z); 0], with Z_B the top two rows.

Both give the square extended Jacobian J = [j; d(e^a)/dq] (n, n) with
d e^a_a / dq_k = sum_i dZ_ia/dq_k g_i + Z_ka (c_A K_A)_k, grad A = g = c_A K_A (q - q_rest) (K_A diagonal,
Eq. (2.9)), Eq. (2.10). Its q-derivative (for ||dJ/dq||_F and J-dot qd) needs the second derivative of j,
which for revolute joints is, with lo = min(k, l), hi = max(k, l) and ``model.serial.kinematic_hessian``'s
dJ[:, k, l] = z_lo x J_lin[:, hi]:

    d2 J_lin[:, k] / dq_l dq_p = [p < lo] (z_p x z_lo) x J_lin[:, hi] + z_lo x dJ_lin[:, hi, p].

The kernels read the frames of ``model.serial`` (``forward_kinematics``, ``frame_jacobian``,
``kinematic_hessian``) from a ``ChainData`` and write into a ``TaskData``; none allocates.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from .chain import Chain, chain_data
from .jit import entry, kernel
from .serial import forward_kinematics, frame_jacobian, kinematic_hessian, planar_kinematics
from .spatial import add, cross, row3

M_TASK = 2  # the planar position task (x, y)

# The objective A of Eq. (2.9) on arrays, and the choice of N for r = 1.
TaskObjective = namedtuple(
    "TaskObjective",
    [
        "q_rest",  # (n,) rest posture of A [rad]
        "cK",  # (n,) c_A K_A, the diagonal of the Hessian of A
        "normalized",  # bool: unit N (r = 1 only; the reduced-gradient basis of r > 1 is not normalised)
    ],
)

TaskData = namedtuple(
    "TaskData",
    [
        "f",  # (n,) extended task (p_x, p_y, e^a_1..e^a_r) [m, m, 1/rad...]
        "J",  # (n, n) extended Jacobian df/dq, rows (j; d e^a/dq)
        "Z",  # (n, r) null-space basis: N as one column (r = 1), or [-j_B^-1 j_R; I] (r > 1)
        "dZ",  # (n, r, n) dZ[i, a, l] = d Z_ia / d q_l
        "d2Z",  # (n, r, n, n) d2Z[i, a, l, p] = d2 Z_ia / d q_l d q_p
        "g",  # (n,) grad A
        "dJ",  # (n, n, n) dJ[i, k, l] = d J_ik / d q_l of the extended Jacobian
        "ad",  # (n,) J-dot qd of the extended task (at qdd = 0)
        "nu",  # (4,) scratch: ||N|| and its q-derivatives for the normalised N (r = 1, n = 3)
    ],
)


def task_data(n: int) -> TaskData:
    """Preallocated workspace of the extended task of an n-joint chain (n >= 3)."""
    if n < M_TASK + 1:
        raise ValueError(f"the planar position task needs n >= {M_TASK + 1} joints (redundancy r = n - 2 >= 1), "
                         f"got n = {n}")
    r = n - M_TASK
    return TaskData(f=np.zeros(n), J=np.zeros((n, n)), Z=np.zeros((n, r)), dZ=np.zeros((n, r, n)),
                    d2Z=np.zeros((n, r, n, n)), g=np.zeros(n), dJ=np.zeros((n, n, n)), ad=np.zeros(n),
                    nu=np.zeros(4))


def task_objective(q_rest, cK, normalized: bool = True) -> TaskObjective:
    """The TaskObjective of A, Eq. (2.9): rest posture, c_A K_A (diagonal) and the choice of N (r = 1)."""
    q_rest = np.ascontiguousarray(q_rest, dtype=float)
    cK = np.ascontiguousarray(np.broadcast_to(np.asarray(cK, float), q_rest.shape))
    return TaskObjective(q_rest=q_rest, cK=cK, normalized=bool(normalized))


# ---------------------------------------------------------------------------------------------
# Kernels.


@kernel
def _cross_rows(a0, a1, a2, b0, b1, b2):
    """(a0, a1, a2) x (b0, b1, b2)."""
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@kernel
def jacobian_second(data, k, l, p):
    """d2 J_lin[:, k] / dq_l dq_p of a revolute chain (module docstring), after ``kinematic_hessian``."""
    lo, hi = min(k, l), max(k, l)
    zlo = row3(data.z, lo)
    term = cross(zlo, (data.dJ[0, hi, p], data.dJ[1, hi, p], data.dJ[2, hi, p]))
    if p < lo:
        term = add(term, cross(cross(row3(data.z, p), zlo), (data.J[0, hi], data.J[1, hi], data.J[2, hi])))
    return term


@kernel
def _cross_null_row(data, task, normalized):
    """N = j_row0 x j_row1 and dN[:, 0, l] = dN/dq_l (n = 3, r = 1), Eq. (2.8); unit N if ``normalized``."""
    J, dJ, Z, dZ = data.J, data.dJ, task.Z, task.dZ
    N = _cross_rows(J[0, 0], J[0, 1], J[0, 2], J[1, 0], J[1, 1], J[1, 2])
    for l in range(3):
        d = add(_cross_rows(dJ[0, 0, l], dJ[0, 1, l], dJ[0, 2, l], J[1, 0], J[1, 1], J[1, 2]),
                _cross_rows(J[0, 0], J[0, 1], J[0, 2], dJ[1, 0, l], dJ[1, 1, l], dJ[1, 2, l]))
        for i in range(3):
            dZ[i, 0, l] = d[i]
    if not normalized:
        for i in range(3):
            Z[i, 0] = N[i]
        return
    nu = math.sqrt(N[0] * N[0] + N[1] * N[1] + N[2] * N[2])
    inv = 1.0 / nu
    task.nu[0] = nu
    for i in range(3):
        Z[i, 0] = N[i] * inv
    for l in range(3):  # d(N/nu) = (I - Nu Nu^T) dN / nu
        proj = Z[0, 0] * dZ[0, 0, l] + Z[1, 0] * dZ[1, 0, l] + Z[2, 0] * dZ[2, 0, l]
        task.nu[1 + l] = proj  # d nu / dq_l
        for i in range(3):
            dZ[i, 0, l] = (dZ[i, 0, l] - Z[i, 0] * proj) * inv


@kernel
def _reduced_gradient_basis(data, task, n):
    """Z = [-j_B^-1 j_R; I] and dZ/dq_l = [-j_B^-1 (dj/dq_l) Z; 0] (r = n - 2 > 1, module docstring).

    Returns (b00, b01, b10, b11), the entries of j_B^-1.
    """
    J, dJ, Z, dZ = data.J, data.dJ, task.Z, task.dZ
    r = n - 2
    det = J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]
    b00, b01, b10, b11 = J[1, 1] / det, -J[0, 1] / det, -J[1, 0] / det, J[0, 0] / det
    for a in range(r):
        c0, c1 = J[0, 2 + a], J[1, 2 + a]
        Z[0, a] = -(b00 * c0 + b01 * c1)
        Z[1, a] = -(b10 * c0 + b11 * c1)
        for i in range(2, n):
            Z[i, a] = 1.0 if i == 2 + a else 0.0
    for l in range(n):
        for a in range(r):
            # (dj/dq_l) Z[:, a] = dj_B Z_B + dj_R[:, a]
            x0 = dJ[0, 0, l] * Z[0, a] + dJ[0, 1, l] * Z[1, a] + dJ[0, 2 + a, l]
            x1 = dJ[1, 0, l] * Z[0, a] + dJ[1, 1, l] * Z[1, a] + dJ[1, 2 + a, l]
            dZ[0, a, l] = -(b00 * x0 + b01 * x1)
            dZ[1, a, l] = -(b10 * x0 + b11 * x1)  # rows 2.. of dZ stay 0 (``task_data`` allocates zeros)
    return b00, b01, b10, b11


@kernel
def position_task(chain, data, task, obj, q, with_objective):
    """The extended task f = (p_e, e^a) and its Jacobian J = [j; d e^a/dq] into ``task``, Eqs (2.8)-(2.10).

    After ``forward_kinematics``, ``frame_jacobian`` and ``kinematic_hessian`` (or ``planar_kinematics``) at q on
    ``data``. r = 1: e^a =
    N . grad A with N the generalised cross product of the rows of j (``obj.normalized``: unit N); r > 1:
    e^a = Z^T grad A with the reduced-gradient basis Z (module docstring). Without the objective only the
    first two entries of f and rows of J (p_e and j) are written.
    """
    n = chain.n
    f, J = task.f, task.J
    f[0], f[1] = data.ee_p[0], data.ee_p[1]
    for k in range(n):
        J[0, k] = data.J[0, k]
        J[1, k] = data.J[1, k]
    if not with_objective:
        return
    g, cK = task.g, obj.cK
    for i in range(n):
        g[i] = cK[i] * (q[i] - obj.q_rest[i])
    r = n - 2
    if r == 1:
        _cross_null_row(data, task, obj.normalized)
    else:
        _reduced_gradient_basis(data, task, n)
    Z, dZ = task.Z, task.dZ
    rows = 3 if r == 1 else 2  # the reduced-gradient basis: rows 2.. of Z are the identity, of dZ zero
    for a in range(r):
        ea = 0.0 if r == 1 else g[2 + a]
        for i in range(rows):
            ea += Z[i, a] * g[i]
        f[2 + a] = ea
        for k in range(n):
            acc = Z[k, a] * cK[k]
            for i in range(rows):
                acc += dZ[i, a, k] * g[i]
            J[2 + a, k] = acc


@kernel
def _cross_null_row_d2(data, task, normalized):
    """d2N[:, 0, l, p] of N = j_row0 x j_row1 (n = 3), after ``_cross_null_row``; quotient rule if ``normalized``.

    d2(a x b) = d2a x b + da_l x db_p + da_p x db_l + a x d2b, a and b the rows of j.
    """
    J, dJ, Z, dZ, d2Z = data.J, data.dJ, task.Z, task.dZ, task.d2Z
    for l in range(3):
        for p in range(l, 3):
            s0, s1, s2 = jacobian_second(data, 0, l, p), jacobian_second(data, 1, l, p), jacobian_second(data, 2, l, p)
            d = add(add(_cross_rows(s0[0], s1[0], s2[0], J[1, 0], J[1, 1], J[1, 2]),
                        _cross_rows(dJ[0, 0, l], dJ[0, 1, l], dJ[0, 2, l], dJ[1, 0, p], dJ[1, 1, p], dJ[1, 2, p])),
                    add(_cross_rows(dJ[0, 0, p], dJ[0, 1, p], dJ[0, 2, p], dJ[1, 0, l], dJ[1, 1, l], dJ[1, 2, l]),
                        _cross_rows(J[0, 0], J[0, 1], J[0, 2], s0[1], s1[1], s2[1])))
            for i in range(3):
                d2Z[i, 0, l, p] = d[i]
                d2Z[i, 0, p, l] = d[i]
    if not normalized:
        return
    # Z, dZ hold Nu = N/nu and dNu; rebuild N = nu Nu, dN = nu dNu + Nu dnu and differentiate N/nu twice.
    nu = task.nu[0]
    for l in range(3):
        for p in range(l, 3):
            dnu_l, dnu_p = task.nu[1 + l], task.nu[1 + p]
            N_dN = 0.0  # dN_l . dN_p + N . d2N
            for i in range(3):
                dNl = nu * dZ[i, 0, l] + Z[i, 0] * dnu_l
                dNp = nu * dZ[i, 0, p] + Z[i, 0] * dnu_p
                N_dN += dNl * dNp + nu * Z[i, 0] * d2Z[i, 0, l, p]
            d2nu = N_dN / nu - dnu_l * dnu_p / nu
            for i in range(3):
                dNl = nu * dZ[i, 0, l] + Z[i, 0] * dnu_l
                dNp = nu * dZ[i, 0, p] + Z[i, 0] * dnu_p
                x = (d2Z[i, 0, l, p] / nu - (dNl * dnu_p + dNp * dnu_l + nu * Z[i, 0] * d2nu) / nu**2
                     + 2.0 * Z[i, 0] * dnu_l * dnu_p / nu**2)
                d2Z[i, 0, l, p] = x
                d2Z[i, 0, p, l] = x


@kernel
def _reduced_gradient_basis_d2(data, task, n, Binv):
    """d2Z[:, a, l, p] of the reduced-gradient basis (module docstring), after ``_reduced_gradient_basis``."""
    dJ, Z, dZ, d2Z = data.dJ, task.Z, task.dZ, task.d2Z
    b00, b01, b10, b11 = Binv
    r = n - 2
    for l in range(n):
        for p in range(l, n):
            for a in range(r):
                x0 = (dJ[0, 0, p] * dZ[0, a, l] + dJ[0, 1, p] * dZ[1, a, l]
                      + dJ[0, 0, l] * dZ[0, a, p] + dJ[0, 1, l] * dZ[1, a, p])
                x1 = (dJ[1, 0, p] * dZ[0, a, l] + dJ[1, 1, p] * dZ[1, a, l]
                      + dJ[1, 0, l] * dZ[0, a, p] + dJ[1, 1, l] * dZ[1, a, p])
                for k in range(n):  # (d2j/dq_l dq_p) Z[:, a]
                    if Z[k, a] != 0.0:
                        s = jacobian_second(data, k, l, p)
                        x0 += s[0] * Z[k, a]
                        x1 += s[1] * Z[k, a]
                v0, v1 = -(b00 * x0 + b01 * x1), -(b10 * x0 + b11 * x1)
                d2Z[0, a, l, p] = d2Z[0, a, p, l] = v0
                d2Z[1, a, l, p] = d2Z[1, a, p, l] = v1
                for i in range(2, n):
                    d2Z[i, a, l, p] = d2Z[i, a, p, l] = 0.0


@kernel
def position_task_dq(chain, data, task, obj, qd, with_objective):
    """task.dJ[i, k, l] = d J_ik / d q_l of the extended Jacobian (2.10) and task.ad = J-dot qd, after position_task.

    Rows 0..1 are those of j (``kinematic_hessian``); row 2 + a is the Hessian of e^a_a,
    d2 e^a/dq_k dq_l = sum_i d2Z_ia/dq_k dq_l g_i + dZ_la/dq_k cK_l + dZ_ka/dq_l cK_k. J-dot qd = sum_kl dJ[:, k, l]
    qd_k qd_l. Without the objective only rows 0..1.
    """
    n = chain.n
    dJ, ad = task.dJ, task.ad
    nt = n if with_objective else 2
    for i in range(2):
        for k in range(n):
            for l in range(n):
                dJ[i, k, l] = data.dJ[i, k, l]
    if with_objective:
        r = n - 2
        if r == 1:
            _cross_null_row_d2(data, task, obj.normalized)
        else:
            det = data.J[0, 0] * data.J[1, 1] - data.J[0, 1] * data.J[1, 0]
            Binv = (data.J[1, 1] / det, -data.J[0, 1] / det, -data.J[1, 0] / det, data.J[0, 0] / det)
            _reduced_gradient_basis_d2(data, task, n, Binv)
        g, cK, dZ, d2Z = task.g, obj.cK, task.dZ, task.d2Z
        for a in range(r):
            for k in range(n):
                for l in range(n):
                    acc = dZ[l, a, k] * cK[l] + dZ[k, a, l] * cK[k]
                    for i in range(n):
                        acc += d2Z[i, a, k, l] * g[i]
                    dJ[2 + a, k, l] = acc
    for i in range(nt):
        acc = 0.0
        for k in range(n):
            for l in range(n):
                acc += dJ[i, k, l] * qd[k] * qd[l]
        ad[i] = acc


@kernel
def extended_kinematics(chain, data, task, obj, q, with_objective):
    """Frames, j and dj/dq at q (a planar chain: ``planar_kinematics``), then the extended task and its Jacobian
    (``position_task``), Eqs (2.8)-(2.10)."""
    if chain.planar:
        planar_kinematics(chain, data, q)
    else:
        forward_kinematics(chain, data, q)
        frame_jacobian(chain, data)
        kinematic_hessian(chain, data)
    position_task(chain, data, task, obj, q, with_objective)


# ---------------------------------------------------------------------------------------------
# Entries and the allocating API.


@entry
def extended_into(chain, data, task, obj, q, qd, with_objective, second):
    """``extended_kinematics`` at q, and with ``second`` dJ/dq and J-dot qd at (q, qd) (``position_task_dq``)."""
    extended_kinematics(chain, data, task, obj, q, with_objective)
    if second:
        position_task_dq(chain, data, task, obj, qd, with_objective)


def extended_task(chain: Chain, q, q_rest, cK, normalized: bool = True, qd=None) -> TaskData:
    """The extended task of a planar chain at q (and its q-derivatives at qd if given), Eqs (2.8)-(2.10).

    Returns the filled ``TaskData``: f (n,), J (n, n), the basis Z (n, r), dJ/dq and J-dot qd (with qd).
    """
    data, task = chain_data(chain), task_data(chain.n)
    q = np.ascontiguousarray(q, dtype=float)
    second = qd is not None
    qd = np.ascontiguousarray(np.zeros(chain.n) if qd is None else qd, dtype=float)
    extended_into(chain, data, task, task_objective(q_rest, cK, normalized), q, qd, True, second)
    return task
