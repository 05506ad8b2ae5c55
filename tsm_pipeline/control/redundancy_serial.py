"""Redundancy resolution over n joints on arrays, shared by the task-space baselines on the generic serial core.

The array forms of ``control.redundancy``: J_hat = j(q, X_hat), the end-effector rows of the Jacobian of the chain
with the estimated link lengths, J_hat-dot(q, u) u (``model.serial.frame_bias_acceleration``), the pseudo-inverse
J_hat# y = J_hat^T (J_hat J_hat^T + mu^2 I)^-1 y (2 x 2), P = I - J_hat# J_hat, and the model terms M_hat qdd +
C_hat(q, u) u + G_hat by the RNEA of a chain (the true one: an arm on the generic core has no inertial estimate
yet, as ``uncertainty.Y_hat: null`` on the paper's arm). Also the step parts every generic law shares: the
extended task, compiled once (``extended``, ``extended_dq``), and what a baseline shows as s (``shown_rate``).
Vectors are arrays of n.
"""

from __future__ import annotations

from ..model.extended import extended_kinematics, position_task_dq
from ..model.jit import kernel
from ..model.serial import forward_kinematics, frame_bias_acceleration, frame_jacobian, link_inertias, rnea


@kernel
def extended(chain, data, task, obj, q, with_objective):
    """``model.extended.extended_kinematics`` (the sensor's and J_hat's)."""
    extended_kinematics(chain, data, task, obj, q, with_objective)


@kernel
def extended_dq(chain, data, task, obj, qd, with_objective):
    """``model.extended.position_task_dq``: dJ_hat/dq for ||dJ_hat/dq||_F of ``true_norms``."""
    position_task_dq(chain, data, task, obj, qd, with_objective)


@kernel
def shown_rate(work):
    """What a task-space baseline records as s: the e^e-dot it used; it has no state (w = 0)."""
    work.s[0], work.s[1] = work.ed[0], work.ed[1]
    work.w[0] = work.w[1] = 0.0


@kernel
def pinv2(J, mu2, y0, y1, n):
    """(J J^T + mu2 I)^-1 y for the 2 x n J (the end-effector rows of a Jacobian), a 2-tuple."""
    a00, a01, a11 = mu2, 0.0, mu2
    for k in range(n):
        a00 += J[0, k] * J[0, k]
        a01 += J[0, k] * J[1, k]
        a11 += J[1, k] * J[1, k]
    det = a00 * a11 - a01 * a01
    return (a11 * y0 - a01 * y1) / det, (a00 * y1 - a01 * y0) / det


@kernel
def transpose_into(J, b0, b1, out, n):
    """out = J^T (b0, b1) for the 2 x n J."""
    for k in range(n):
        out[k] = J[0, k] * b0 + J[1, k] * b1


@kernel
def null_project_into(J, mu2, xi, out, n):
    """out = P xi = xi - J_hat# (J_hat xi), the part of xi that J_hat does not see."""
    j0 = j1 = 0.0
    for k in range(n):
        j0 += J[0, k] * xi[k]
        j1 += J[1, k] * xi[k]
    y0, y1 = pinv2(J, mu2, j0, j1, n)
    for k in range(n):
        out[k] = xi[k] - (J[0, k] * y0 + J[1, k] * y1)


@kernel
def estimated_jacobian(chain_hat, data_hat, q, qd):
    """J_hat (data_hat.J, rows 0-1) and J_hat-dot(q, qd) qd (data_hat.a_ee[0:2]) of the chain with X_hat at q."""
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


