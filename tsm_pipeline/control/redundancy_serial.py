"""Redundancy resolution over n joints on arrays, shared by the task-space baselines on the generic serial core.

The array forms of ``control.redundancy`` for a task of m rows (``model.extended``'s task spaces): J_hat, the task
rows of the Jacobian of the chain with the estimated link lengths, J_hat-dot(q, u) u
(``model.serial.frame_bias_acceleration``), the pseudo-inverse J_hat# y = J_hat^T (J_hat J_hat^T + mu^2 I)^-1 y
(m x m; ``model.small_linalg.gram_solve``), P = I - J_hat# J_hat, and the model terms M_hat qdd + C_hat(q, u) u +
G_hat by the RNEA of a chain (the true one: an arm on the generic core has no inertial estimate yet, as
``uncertainty.Y_hat: null`` on the paper's arm). Also the step parts every generic law shares: the extended task,
compiled once (``extended``, ``extended_dq``), and what a baseline shows as s (``shown_rate``). Vectors are arrays
of n; m-vectors live in the estimated chain's ``TaskData`` (y, b).
"""

from __future__ import annotations

from ..model.extended import error_jacobian, extended_kinematics, task_jacobian_dq
from ..model.jit import kernel
from ..model.serial import forward_kinematics, frame_bias_acceleration, frame_jacobian, link_inertias, rnea
from ..model.small_linalg import gram_solve


@kernel
def extended(chain, data, task, obj, q, with_objective, full):
    """``model.extended.extended_kinematics`` (the sensor's and J_hat's; ``full``: the rows d e^a/dq also for r > 1)."""
    extended_kinematics(chain, data, task, obj, q, with_objective, full)


@kernel
def extended_dq(chain, data, task, obj, qd, with_objective):
    """``model.extended.task_jacobian_dq``: dJ_hat/dq for ||dJ_hat/dq||_F of ``true_norms``."""
    task_jacobian_dq(chain, data, task, obj, qd, with_objective)


@kernel
def shown_rate(work, m):
    """What a task-space baseline records as s: the e^e-dot it used (m components); it has no state (w = 0)."""
    for i in range(m):
        work.s[i] = work.ed[i]
        work.w[i] = 0.0


@kernel
def task_rows(data, task, obj, n):
    """task.J[:m] = the task rows j of the frame Jacobian in ``data`` (the kinematic rows), after frame_jacobian."""
    for i in range(len(obj.rows)):
        row = obj.rows[i]
        for k in range(n):
            task.J[i, k] = data.J[row, k]


@kernel
def error_rows(data, task, obj, R_d, n):
    """task.J[:m] = de/dq, the task error's Jacobian (``model.extended.error_jacobian``: the spatial pose's
    orientation rows E J_omega against R_d), and task.b = its J-dot qd part, the task rows of data.a_ee (orientation
    rows mapped by E), after ``estimated_jacobian``."""
    task_rows(data, task, obj, n)
    for i in range(len(obj.rows)):
        task.b[i] = data.a_ee[obj.rows[i]]
    error_jacobian(data, task, obj, R_d, n)


@kernel
def pinv_solve(J, mu2, task, m, n):
    """task.y <- (J J^T + mu2 I)^-1 task.y for the m x n J (the first m rows of J)."""
    gram_solve(J, mu2, task.y, task.G, task.piv, m, n)


@kernel
def transpose_into(J, b, out, m, n):
    """out = J^T b for the m x n J."""
    for k in range(n):
        acc = J[0, k] * b[0]
        for i in range(1, m):
            acc += J[i, k] * b[i]
        out[k] = acc


@kernel
def null_project_into(J, mu2, xi, out, task, m, n):
    """out = P xi = xi - J_hat# (J_hat xi), the part of xi that J_hat (m x n) does not see."""
    y = task.y
    for i in range(m):
        acc = 0.0
        for k in range(n):
            acc += J[i, k] * xi[k]
        y[i] = acc
    pinv_solve(J, mu2, task, m, n)
    for k in range(n):
        acc = J[0, k] * y[0]
        for i in range(1, m):
            acc += J[i, k] * y[i]
        out[k] = xi[k] - acc


@kernel
def estimated_jacobian(chain_hat, data_hat, q, qd):
    """The frame Jacobian J_hat (data_hat.J) and J_hat-dot(q, qd) qd (data_hat.a_ee) of the chain with X_hat at q."""
    forward_kinematics(chain_hat, data_hat, q)
    frame_jacobian(chain_hat, data_hat)
    frame_bias_acceleration(chain_hat, data_hat, qd)


@kernel
def model_torque_into(chain_m, data_m, q, u, a, out, n):
    """out = M_hat(q) a + C_hat(q, u) u + G_hat(q) by the RNEA of ``chain_m``, Eq. (2.1)."""
    forward_kinematics(chain_m, data_m, q)
    link_inertias(chain_m, data_m)
    rnea(chain_m, data_m, u, a, 1.0)
    for k in range(n):
        out[k] = data_m.tau[k]
