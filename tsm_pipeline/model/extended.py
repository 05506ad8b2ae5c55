"""The extended task of a serial chain on the generic core, any task space and degree of redundancy, Eqs (2.8)-(2.10).

The primary task is m rows of the end effector's frame (``model.serial``'s frame Jacobian, linear rows then
angular rows, base-aligned), its task space one of

- ``PLANAR_POSITION`` (x, y), m = 2: the paper's task;
- ``PLANAR_POSE`` (x, y, phi), m = 3, phi the end effector's angle in the plane: phi = q_1 + ... + q_n + the angle
  of the end-effector placement (unwrapped), its Jacobian row the angular z row (all ones), a planar chain only;
- ``SPATIAL_POSITION`` (x, y, z), m = 3;
- ``SPATIAL_POSE``, m = 6: the position and the orientation, whose error is the vector part of the error quaternion
  (``model.orientation``; the orientation has no coordinates, so its entries of f are 0 and ``task_error`` gives e).

j (m, n) are those rows and r = n - m >= 1 the degree of redundancy. The extended task appends r components e^a of
the objective's gradient in the null space of j: e^a = Z^T grad A with Z = N (r = 1, the generalised cross product
of the rows of j; ``normalized``: the unit N) or the reduced-gradient basis [-j_B^-1 j_R; I] (r > 1),
``model.null_space``. Both give the square extended Jacobian J = [j; d(e^a)/dq] (n, n) with
d e^a_a / dq_k = sum_i dZ_ia/dq_k g_i + Z_ka (c_A K_A)_k, grad A = g = c_A K_A (q - q_rest) (K_A diagonal,
Eq. (2.9)), Eq. (2.10), and its q-derivative from the second derivatives of j and Z.

The error of the task against a desired motion (``task_error``): e = (f - (p_d, phi_d), e_o, e^a), e-dot = J qd -
(p_d', phi_d', E R_e omega_d, 0) and the task's desired acceleration (p_d'', phi_d'', a_d, 0), where for the spatial
pose J's orientation rows become E J_omega = de_o/dq (``error_jacobian``). The kernels read the frames of
``model.serial`` from a ``ChainData`` and write into a ``TaskData``; none allocates.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba.extending import overload

from .chain import Chain, chain_data
from .jit import entry, kernel
from .null_space import (
    cross_null_row,
    cross_null_row_d2,
    gcp_basis,
    gcp_basis_d2,
    gcp_null_row,
    reduced_gradient_basis,
    reduced_gradient_basis_2,
    reduced_gradient_basis_2_d2,
    reduced_gradient_basis_d2,
    reduced_gradient_rate,
    reduced_gradient_transpose,
)
from .orientation import error_map, error_map_transposed, error_quaternion, error_rates
from .serial import chain_kinematics, kinematics_into
from .spatial import ZERO, mat33

PLANAR_POSITION, PLANAR_POSE, SPATIAL_POSITION, SPATIAL_POSE = 0, 1, 2, 3
SPACES = {"planar_position": PLANAR_POSITION, "planar_pose": PLANAR_POSE, "spatial_position": SPATIAL_POSITION,
          "spatial_pose": SPATIAL_POSE}
# The task rows of the frame Jacobian (linear 0-2, angular 3-5) of each task space: the planar angle is row 5.
TASK_ROWS = {PLANAR_POSITION: (0, 1), PLANAR_POSE: (0, 1, 5), SPATIAL_POSITION: (0, 1, 2),
             SPATIAL_POSE: (0, 1, 2, 3, 4, 5)}
TASK_DIMENSION = {space: len(rows) for space, rows in TASK_ROWS.items()}
TASK_POSITIONS = {PLANAR_POSITION: 2, PLANAR_POSE: 2, SPATIAL_POSITION: 3, SPATIAL_POSE: 3}  # the position rows

# The extended task's definition: its task space (the rows of j), the objective A of Eq. (2.9), the choice of N.
TaskObjective = namedtuple(
    "TaskObjective",
    [
        "space",  # int: PLANAR_POSITION, PLANAR_POSE, SPATIAL_POSITION or SPATIAL_POSE
        "m",  # int: the task dimension, TASK_DIMENSION[space] (the kernels take len(rows): a compile-time constant,
        #       so their loops over the m rows unroll; 2x faster for the Panda's reduced-gradient basis)
        "rows",  # (m,) tuple of int: TASK_ROWS[space]; its length, known at compile time, picks the kernels
        "basic",  # (n,) int: the joints in the reduced-gradient basis' order, the m basic ones first (r > 1)
        "q_rest",  # (n,) rest posture of A [rad]
        "cK",  # (n,) c_A K_A, the diagonal of the Hessian of A
        "normalized",  # bool: unit N (r = 1 only; the reduced-gradient basis of r > 1 is not normalised)
    ],
)

TaskData = namedtuple(
    "TaskData",
    [
        "f",  # (n,) extended task (p_e [, phi], e^a_1..e^a_r) [m, (rad), 1/rad...]
        "J",  # (n, n) extended Jacobian df/dq, rows (j; d e^a/dq) (the spatial pose's error: E J_omega rows)
        "Z",  # (n, r) null-space basis: N as one column (r = 1), or [-j_B^-1 j_R; I] (r > 1)
        "dZ",  # (n, r, n) dZ[i, a, l] = d Z_ia / d q_l
        "d2Z",  # (n, r, n, n) d2Z[i, a, l, p] = d2 Z_ia / d q_l d q_p
        "g",  # (n,) grad A
        "dJ",  # (n, n, n) dJ[i, k, l] = d J_ik / d q_l of the extended Jacobian (kinematic rows)
        "ad",  # (n,) J-dot qd of the extended task (at qdd = 0)
        "nu",  # (n + 1,) ||N|| and its q-derivatives for the normalised N (r = 1)
        # workspace of the bases of any m (model.null_space) and of the baselines' solves
        "N", "dN",  # (n,), (n, n): the generalised cross product and dN[k, l] = dN_k/dq_l (r = 1, m > 2)
        "P", "T", "V", "B",  # (n, m), (n,), (n, m), (n, m, m): j^+, tr(P dj_l), dj_l N, dj_l P
        "D2",  # (m, n) d2 j / dq_l dq_p of one pair (l, p)
        "lu", "piv", "G",  # (m, m) LU factors, (m,) pivots, (m, m) j j^T or J J^T + mu^2 I
        "y", "b",  # (m,) vectors: a solve's right-hand side, a task-space vector
        "h", "u",  # (m,) h = j_B^-T g_B and (n,) the work vector of the basis' operators (r > 1, model.null_space)
    ],
)


def task_data(n: int, m: int = 2) -> TaskData:
    """Preallocated workspace of the extended task of an n-joint chain with an m-dimensional task (n >= m + 1)."""
    if n < m + 1:
        raise ValueError(f"a task of dimension m = {m} needs n >= {m + 1} joints (redundancy r = n - m >= 1), "
                         f"got n = {n}")
    r, z = n - m, np.zeros
    return TaskData(f=z(n), J=z((n, n)), Z=z((n, r)), dZ=z((n, r, n)), d2Z=z((n, r, n, n)), g=z(n), dJ=z((n, n, n)),
                    ad=z(n), nu=z(n + 1), N=z(n), dN=z((n, n)), P=z((n, m)), T=z(n), V=z((n, m)), B=z((n, m, m)),
                    D2=z((m, n)), lu=z((m, m)), piv=np.zeros(m, dtype=np.int64), G=z((m, m)), y=z(m), b=z(m),
                    h=z(m), u=z(n))


def task_objective(q_rest, cK, normalized: bool = True, space: int = PLANAR_POSITION, basic=None) -> TaskObjective:
    """The TaskObjective: the task space, A's rest posture and c_A K_A (diagonal) of Eq. (2.9), the choice of N, and
    the basic joints of the reduced-gradient basis (default: the first m, in order; ``basic_joints``)."""
    q_rest = np.ascontiguousarray(q_rest, dtype=float)
    cK = np.ascontiguousarray(np.broadcast_to(np.asarray(cK, float), q_rest.shape))
    n = q_rest.shape[0]
    basic = np.arange(n) if basic is None else np.asarray(basic, dtype=np.int64)
    if sorted(basic.tolist()) != list(range(n)):
        raise ValueError(f"basic joints {basic.tolist()} must order the n = {n} joints 0..{n - 1}, each once")
    if int(space) == PLANAR_POSITION and basic.tolist() != list(range(n)):
        raise ValueError("the planar position task's basis takes the first two joints as basic (its closed form)")
    return TaskObjective(space=int(space), m=TASK_DIMENSION[int(space)], rows=TASK_ROWS[int(space)], q_rest=q_rest,
                         cK=cK, normalized=bool(normalized), basic=np.ascontiguousarray(basic, dtype=np.int64))


def _combinations(n: int, m: int, start: int = 0) -> list[list[int]]:
    """The m-element subsets of start..n-1, in lexicographic order."""
    if m == 0:
        return [[]]
    return [[k, *rest] for k in range(start, n - m + 1) for rest in _combinations(n, m - 1, k + 1)]


def basic_joints(chain: Chain, q, space: int) -> np.ndarray:
    """The joints of the reduced-gradient basis, the m basic ones first, for a run from q (docs/interpretation.md,
    "Redundancy of any degree"): for the planar position task, and whenever r = 1, the joints in order (j_B the
    first m columns, as the paper's arm); else the m joints whose columns j_B of the task rows at q have the largest
    least singular value (the best conditioned partition at the start; the first such in lexicographic order), then
    the others in order. Fixed for the run, so that Z(q) stays smooth."""
    n, m, rows = chain.n, TASK_DIMENSION[space], list(TASK_ROWS[space])
    if space == PLANAR_POSITION or n - m == 1:
        return np.arange(n)
    data = chain_data(chain)
    kinematics_into(chain, data, np.ascontiguousarray(q, dtype=float), np.zeros(n))
    j = data.J[rows]
    best = max(_combinations(n, m), key=lambda cols: (np.linalg.svd(j[:, cols], compute_uv=False)[-1],
                                                      [-c for c in cols]))
    return np.array([*best, *(k for k in range(n) if k not in best)], dtype=np.int64)


# ---------------------------------------------------------------------------------------------
# Kernels.


@kernel
def planar_angle(chain, q):
    """phi = q_1 + ... + q_n + the end-effector placement's angle about z: a planar chain's end-effector angle."""
    phi = math.atan2(chain.ee_R[1, 0], chain.ee_R[0, 0])
    for i in range(chain.n):
        phi += q[i]
    return phi


@kernel
def task_jacobian(chain, data, task, obj, q, with_objective, full):
    """The extended task f = (f_e, e^a) and its Jacobian J = [j; d e^a/dq] into ``task``, Eqs (2.8)-(2.10).

    After ``serial.chain_kinematics`` at q on ``data``. r = 1: e^a = N . grad A with N the generalised cross product
    of the rows of j (``obj.normalized``: unit N); r > 1: e^a = Z^T grad A with the reduced-gradient basis Z
    (``model.null_space``). Without the objective only the first m entries of f and rows of J (f_e and j) are
    written. For r > 1 without ``full`` the rows d e^a/dq (and dZ) are not formed: Z and h = j_B^-T g_B are what
    ``task_error``'s e^a-dot and ``transpose_times`` read (the sensor, the TSM law without ``true_norms``).
    """
    n, m, space = chain.n, len(obj.rows), obj.space
    f, J = task.f, task.J
    for i in range(m):
        row = obj.rows[i]
        if row < 3:
            f[i] = data.ee_p[row]
        elif space == PLANAR_POSE:
            f[i] = planar_angle(chain, q)
        else:
            f[i] = 0.0  # the spatial orientation: its error is task_error's e_o
        for k in range(n):
            J[i, k] = data.J[row, k]
    if not with_objective:
        return
    g, cK = task.g, obj.cK
    for i in range(n):
        g[i] = cK[i] * (q[i] - obj.q_rest[i])
    r = n - m
    full = full or r == 1
    null_basis(data, task, obj, n, full)
    Z, dZ = task.Z, task.dZ
    rows = n if r == 1 else m  # the reduced-gradient basis: rows basic[m:] of Z are the identity, of dZ zero
    basic = obj.basic
    for a in range(r):
        ea = 0.0 if r == 1 else g[basic[m + a]]
        for i in range(rows):
            ea += Z[basic[i], a] * g[basic[i]]
        f[m + a] = ea
        if not full:
            continue
        for k in range(n):
            acc = Z[k, a] * cK[k]
            for i in range(rows):
                acc += dZ[basic[i], a, k] * g[basic[i]]
            J[m + a, k] = acc


@kernel
def task_jacobian_dq(chain, data, task, obj, qd, with_objective):
    """task.dJ[i, k, l] = d J_ik / d q_l of the extended Jacobian (2.10) and task.ad = J-dot qd, after task_jacobian.

    Rows 0..m-1 are those of j (``kinematic_hessian``; for the spatial pose the kinematic rows, not E J_omega's);
    row m + a is the Hessian of e^a_a, d2 e^a/dq_k dq_l = sum_i d2Z_ia/dq_k dq_l g_i + dZ_la/dq_k cK_l +
    dZ_ka/dq_l cK_k. J-dot qd = sum_kl dJ[:, k, l] qd_k qd_l. Without the objective only rows 0..m-1.
    """
    n, m = chain.n, len(obj.rows)
    dJ, ad = task.dJ, task.ad
    nt = n if with_objective else m
    for i in range(m):
        row = obj.rows[i]
        for k in range(n):
            for l in range(n):
                dJ[i, k, l] = data.dJ[row, k, l]
    if with_objective:
        r = n - m
        null_basis_d2(data, task, obj, n)
        g, cK, dZ, d2Z = task.g, obj.cK, task.dZ, task.d2Z
        for a in range(r):
            for k in range(n):
                for l in range(n):
                    acc = dZ[l, a, k] * cK[l] + dZ[k, a, l] * cK[k]
                    for i in range(n):
                        acc += d2Z[i, a, k, l] * g[i]
                    dJ[m + a, k, l] = acc
    for i in range(nt):
        acc = 0.0
        for k in range(n):
            for l in range(n):
                acc += dJ[i, k, l] * qd[k] * qd[l]
        ad[i] = acc


@kernel
def extended_kinematics(chain, data, task, obj, q, with_objective, full):
    """Frames, j and dj/dq at q (``serial.chain_kinematics``), then the extended task and its Jacobian
    (``task_jacobian``; ``full``: its rows d e^a/dq also for r > 1), Eqs (2.8)-(2.10)."""
    # dj/dq (the kinematic Hessian) where it is read: full (dZ, task_jacobian_dq), or the basis of r = 1; r > 1
    # without full acts through the frames
    chain_kinematics(chain, data, q, full or (with_objective and chain.n - len(obj.rows) == 1))
    task_jacobian(chain, data, task, obj, q, with_objective, full)


@kernel
def transpose_times(data, task, obj, y, nt, n, out):
    """out = J^T y for the first nt rows of the extended Jacobian (2.10) in ``task`` (after ``task_jacobian``, full
    or not): the rows of task.J, except the rows d e^a/dq of r > 1, which act through the basis
    (``model.null_space.reduced_gradient_transpose``)."""
    m = len(obj.rows)
    nj = m if nt > m and n - m > 1 else nt
    for k in range(n):
        acc = 0.0
        for i in range(nj):
            acc += task.J[i, k] * y[i]
        out[k] = acc
    if nj < nt:
        reduced_gradient_transpose(data, task, obj.rows, obj.basic, obj.cK, y, m, n, out)


@kernel
def map_orientation_rows(data, task, eta, eps, n):
    """task.J rows 3..5 <- E J_omega, E = eta I - S(eps): the spatial pose's de_o/dq (``model.orientation``)."""
    for k in range(n):
        col = error_map(eta, eps, (data.J[3, k], data.J[4, k], data.J[5, k]))
        task.J[3, k], task.J[4, k], task.J[5, k] = col[0], col[1], col[2]


@kernel
def orientation_error(data, task, qd, R_d, w_d, dw_d, n):
    """(e_o / 2 = eps, E R_e omega_d, a_d) of the spatial pose at qd (``model.orientation.error_rates``), and its rows
    of de/dq, E J_omega, into task.J."""
    R_e, eta, eps = error_quaternion(mat33(data.ee_R), R_d)
    map_orientation_rows(data, task, eta, eps, n)
    omega = (0.0, 0.0, 0.0)
    for k in range(n):
        omega = (omega[0] + data.J[3, k] * qd[k], omega[1] + data.J[4, k] * qd[k], omega[2] + data.J[5, k] * qd[k])
    _, w_err, a_d = error_rates(R_e, eta, eps, omega, w_d, dw_d)
    return eps, w_err, a_d


@kernel
def task_error(chain, data, task, obj, qd, pt, e, ed, pdd):
    """e, e-dot (n) and the task's desired acceleration pdd (n) at qd against pt = ``desired_task``, after
    ``task_jacobian`` (module docstring), Eq. (2.10).

    e = (f_e - f_d, e^a) with f_d = (p_d [, phi_d]) (the spatial pose: e_o = 2 eps of R R_d^T); e-dot = J qd - the
    desired rate, J = de/dq (``error_jacobian``, applied here); pdd = (p_d'' [, phi_d''] [, a_d], 0, ..., 0): the part
    of e-ddot that neither qdd nor J-dot qd makes, p_d'' for the positions (``model.orientation.error_rates``).
    """
    n, m, space = chain.n, len(obj.rows), obj.space
    p, v, a, R_d, w_d, dw_d, phi = pt
    eps, w_err, a_d = orientation_terms(data, task, obj, qd, R_d, w_d, dw_d, n)
    nj = n if n - m == 1 else m  # r > 1: e^a-dot through the basis (``model.null_space.reduced_gradient_rate``)
    for i in range(n):
        acc = 0.0
        if i < nj:
            for k in range(n):
                acc += task.J[i, k] * qd[k]
        ed[i] = acc
        e[i] = task.f[i]
        pdd[i] = 0.0
    if nj < n:
        reduced_gradient_rate(data, task, obj.rows, obj.basic, obj.cK, qd, m, n, ed, m)
    for i in range(m):
        row = obj.rows[i]
        if row < 3:
            e[i] -= p[row]
            ed[i] -= v[row]
            pdd[i] = a[row]
        elif space == PLANAR_POSE:
            e[i] -= phi[0]
            ed[i] -= phi[1]
            pdd[i] = phi[2]
        else:
            o = row - 3
            e[i] = 2.0 * eps[o]
            ed[i] -= w_err[o]
            pdd[i] = a_d[o]


@kernel
def desired_twist(obj, pt, i):
    """(velocity, acceleration) of task row i in the frame's kinematic twist: p_d', p_d'' of a position row, phi_d',
    phi_d'' of the planar angle, omega_d, omega_d' of an orientation row."""
    row = obj.rows[i]
    if row < 3:
        return pt[1][row], pt[2][row]
    if obj.space == PLANAR_POSE:
        return pt[6][1], pt[6][2]
    return pt[4][row - 3], pt[5][row - 3]


# ---------------------------------------------------------------------------------------------
# What depends on the task's dimension, chosen when a loop is compiled: m = len(obj.rows) is part of the record's
# type, so a loop carries the kernels of its own task only (the planar position task's loop: the closed forms of
# m = 2, as before the other task spaces; the spatial pose's: the orientation error). In Python (NUMBA_DISABLE_JIT
# too) each function below takes the same branch at run time.


def _dimension(obj) -> int:
    """m of a TaskObjective's numba type: the length of its rows tuple."""
    return obj.types[obj.fields.index("rows")].count


@kernel
def _null_basis_2(data, task, obj, n, full):
    if n == 3:
        cross_null_row(data, task, obj.normalized)
    else:
        reduced_gradient_basis_2(data, task, n, full)


@kernel
def _null_basis_any(data, task, obj, n, full):
    m = len(obj.rows)
    if n - m == 1:
        gcp_null_row(data, task, obj.rows, m, n)
        gcp_basis(task, obj.normalized, n)
    else:
        reduced_gradient_basis(data, task, obj.rows, obj.basic, m, n, full)


def null_basis(data, task, obj, n, full):
    """Z and dZ of the task rows j in ``task`` (``model.null_space``): for m = 2 the closed forms (N = j_row0 x
    j_row1, or the reduced-gradient basis with the 2 x 2 inverse), else the generalised cross product (r = 1) or the
    reduced-gradient basis by LU (r > 1: also h = j_B^-T g_B, and dZ only if ``full``)."""
    (_null_basis_2 if obj.m == 2 else _null_basis_any)(data, task, obj, n, full)


@overload(null_basis, inline="always")
def _null_basis_typed(data, task, obj, n, full):
    return _null_basis_2.py_func if _dimension(obj) == 2 else _null_basis_any.py_func


@kernel
def _null_basis_d2_2(data, task, obj, n):
    if n == 3:
        cross_null_row_d2(data, task, obj.normalized)
    else:
        det = data.J[0, 0] * data.J[1, 1] - data.J[0, 1] * data.J[1, 0]
        Binv = (data.J[1, 1] / det, -data.J[0, 1] / det, -data.J[1, 0] / det, data.J[0, 0] / det)
        reduced_gradient_basis_2_d2(data, task, n, Binv)


@kernel
def _null_basis_d2_any(data, task, obj, n):
    m = len(obj.rows)
    if n - m == 1:
        gcp_basis_d2(data, task, obj.rows, obj.normalized, m, n)
    else:
        reduced_gradient_basis_d2(data, task, obj.rows, obj.basic, m, n)


def null_basis_d2(data, task, obj, n):
    """d2Z of the task's basis after ``null_basis`` (``model.null_space``), m = 2 or any m as ``null_basis``."""
    (_null_basis_d2_2 if obj.m == 2 else _null_basis_d2_any)(data, task, obj, n)


@overload(null_basis_d2, inline="always")
def _null_basis_d2_typed(data, task, obj, n):
    return _null_basis_d2_2.py_func if _dimension(obj) == 2 else _null_basis_d2_any.py_func


@kernel
def _no_orientation_terms(data, task, obj, qd, R_d, w_d, dw_d, n):
    return ZERO, ZERO, ZERO


@kernel
def _orientation_terms(data, task, obj, qd, R_d, w_d, dw_d, n):
    return orientation_error(data, task, qd, R_d, w_d, dw_d, n)


def orientation_terms(data, task, obj, qd, R_d, w_d, dw_d, n):
    """(eps, E R_e omega_d, a_d) and de_o/dq into task.J of the spatial pose (``orientation_error``); zeros for the
    task spaces without an orientation error (m < 6)."""
    return (_orientation_terms if obj.m == 6 else _no_orientation_terms)(data, task, obj, qd, R_d, w_d, dw_d, n)


@overload(orientation_terms, inline="always")
def _orientation_terms_typed(data, task, obj, qd, R_d, w_d, dw_d, n):
    return _orientation_terms.py_func if _dimension(obj) == 6 else _no_orientation_terms.py_func


@kernel
def _error_jacobian_none(data, task, obj, R_d, n):
    return


@kernel
def _error_jacobian_pose(data, task, obj, R_d, n):
    _, eta, eps = error_quaternion(mat33(data.ee_R), R_d)
    map_orientation_rows(data, task, eta, eps, n)
    b = task.b  # the task rows of J-dot qd (``control.redundancy_serial.error_rows``): E on the orientation
    mapped = error_map(eta, eps, (b[3], b[4], b[5]))
    b[3], b[4], b[5] = mapped[0], mapped[1], mapped[2]


def error_jacobian(data, task, obj, R_d, n):
    """The Jacobian of the task error de/dq in task.J, after ``task_jacobian``: for the spatial pose its orientation
    rows E J_omega at the end effector's rotation against R_d (a 9-tuple), and E on task.b[3:6] (the rows of J-dot
    qd); the other task spaces' J already is de/dq."""
    (_error_jacobian_pose if obj.m == 6 else _error_jacobian_none)(data, task, obj, R_d, n)


@overload(error_jacobian, inline="always")
def _error_jacobian_typed(data, task, obj, R_d, n):
    return _error_jacobian_pose.py_func if _dimension(obj) == 6 else _error_jacobian_none.py_func


@kernel
def _transposed_none(data, obj, R_d, b):
    return


@kernel
def _transposed_pose(data, obj, R_d, b):
    _, eta, eps = error_quaternion(mat33(data.ee_R), R_d)
    mapped = error_map_transposed(eta, eps, (b[3], b[4], b[5]))
    b[3], b[4], b[5] = mapped[0], mapped[1], mapped[2]


def error_transposed(data, obj, R_d, b):
    """b <- D^T b with de/dq = D j: E^T on the spatial pose's orientation rows b[3:6], the identity otherwise (the
    feedback J_e^T b = j^T (D^T b) of a transpose law)."""
    (_transposed_pose if obj.m == 6 else _transposed_none)(data, obj, R_d, b)


@overload(error_transposed, inline="always")
def _error_transposed_typed(data, obj, R_d, b):
    return _transposed_pose.py_func if _dimension(obj) == 6 else _transposed_none.py_func


# ---------------------------------------------------------------------------------------------
# Entries and the allocating API.


@entry
def extended_into(chain, data, task, obj, q, qd, with_objective, second):
    """``extended_kinematics`` at q, and with ``second`` dJ/dq and J-dot qd at (q, qd) (``task_jacobian_dq``)."""
    extended_kinematics(chain, data, task, obj, q, with_objective, True)
    if second:
        task_jacobian_dq(chain, data, task, obj, qd, with_objective)


@entry
def task_error_into(chain, data, task, obj, q, qd, pt, e, ed, pdd):
    """``extended_kinematics`` at q with the objective, then ``task_error`` at qd against pt (Python's)."""
    extended_kinematics(chain, data, task, obj, q, True, True)
    task_error(chain, data, task, obj, qd, pt, e, ed, pdd)


@entry
def transpose_times_into(chain, data, task, obj, q, y, nt, full, out):
    """``extended_kinematics`` at q with the objective (the rows d e^a/dq formed if ``full``), then out = J^T y of
    its first nt rows (``transpose_times``)."""
    extended_kinematics(chain, data, task, obj, q, True, full)
    transpose_times(data, task, obj, y, nt, chain.n, out)


def extended_task(chain: Chain, q, q_rest, cK, normalized: bool = True, qd=None,
                  space: int = PLANAR_POSITION, basic=None) -> TaskData:
    """The extended task of a chain at q (and its q-derivatives at qd if given), Eqs (2.8)-(2.10); ``basic`` the basic
    joints of the reduced-gradient basis (default: the first m).

    Returns the filled ``TaskData``: f (n,), J (n, n) (kinematic rows j), the basis Z (n, r), dJ/dq and J-dot qd
    (with qd).
    """
    obj = task_objective(q_rest, cK, normalized, space, basic)
    data, task = chain_data(chain), task_data(chain.n, obj.m)
    q = np.ascontiguousarray(q, dtype=float)
    second = qd is not None
    qd = np.ascontiguousarray(np.zeros(chain.n) if qd is None else qd, dtype=float)
    extended_into(chain, data, task, obj, q, qd, True, second)
    return task
