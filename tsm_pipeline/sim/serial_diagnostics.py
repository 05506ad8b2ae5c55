"""The hypotheses of Theorem 1 along a recorded motion of a serial chain of any n (the generic core).

The audit of ``sim.diagnostics`` (its docstring says what each quantity is and which bound it is paired with) on
``model.serial`` and ``model.extended``, for a planar arm: the same names, ``contract.DIAGNOSTICS``, in its order.
J is the task Jacobian of the run: the extended one (n x n), or j (m x n) when the TSM controller runs without A
(the kinematic rows j of a pose task, which its error's de/dq is at e = 0);
det_J is the determinant of the true extended Jacobian; D the friction (2.3) with its constants per joint.
"""

from __future__ import annotations

import numpy as np

from ..config.schemas import RunConfig
from ..model import serial as se
from ..model.chain import chain_data
from .arm_chain import controller_chain, true_chain
from .audit import audit_constants, paired_with_bounds
from .bounds_estimate import TaskAt
from .compile import bounds_params, run_objective


def friction_torque(q: np.ndarray, qd: np.ndarray, q_init, d: np.ndarray) -> np.ndarray:
    """(N, n) D = d0 (q - q(0)) + d1 qd + (d2 + d3 exp(-d4 ||qd||^2)) sign(qd), Eq. (2.3), d (5, n) per joint."""
    ex = np.exp(-d[4] * np.sum(qd**2, axis=1)[:, None])
    return d[0] * (q - np.asarray(q_init, float)) + d[1] * qd + (d[2] + d[3] * ex) * np.sign(qd)


def serial_diagnostics(cfg: RunConfig, t: np.ndarray, q: np.ndarray, qd: np.ndarray) -> dict[str, np.ndarray]:
    """Per-sample diagnostics of a planar arm's run, each (N,), keyed by the names of ``contract.DIAGNOSTICS``."""
    chain, d = true_chain(cfg)
    b = bounds_params(cfg)
    with_obj, delta = audit_constants(cfg.controller)
    n, nt, n_s = chain.n, chain.n if with_obj else cfg.task_dimensions[0], t.shape[0]
    obj = run_objective(cfg, chain)
    true_ext, true_task = TaskAt(chain, obj, True), TaskAt(chain, obj, with_obj)
    hat = TaskAt(controller_chain(cfg, chain), obj, with_obj)
    data = chain_data(chain)
    q, qd = np.ascontiguousarray(q, float), np.ascontiguousarray(qd, float)
    J, J_hat, Minv = np.empty((n_s, nt, n)), np.empty((n_s, nt, n)), np.empty((n_s, n, n))
    norm_dJ, det_J = np.empty(n_s), np.empty(n_s)
    for i in range(n_s):
        qi = q[i]
        det_J[i] = np.linalg.det(true_ext(qi).J)
        tk = true_task(qi, second=True)
        J[i], norm_dJ[i] = tk.J[:nt], np.linalg.norm(tk.dJ[:nt])
        J_hat[i] = hat(qi).J[:nt]
        se.crba_into(chain, data, qi)
        Minv[i] = np.linalg.inv(data.M)
    A = J_hat @ Minv @ np.swapaxes(J_hat, 1, 2)
    lambda_min = np.linalg.eigvalsh(0.5 * (A + np.swapaxes(A, 1, 2)))[:, 0]
    norm_D = np.linalg.norm(friction_torque(q, qd, cfg.robot.q_init, d), axis=1)
    return paired_with_bounds(q, qd, cfg.robot.q_init, obj.q_rest, b, with_obj, delta, J, J_hat, norm_dJ, Minv,
                              lambda_min, norm_D, det_J)
