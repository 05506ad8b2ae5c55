"""Theorem 1's audit: the quantities along a motion paired with the bounds the controller was given.

The one assembly of ``contract.DIAGNOSTICS`` that both audits share: the closed-form 3R's (``sim.diagnostics``)
and a serial chain's (``sim.serial_diagnostics``), which differ only in how they compute J, J_hat, dJ/dq, M^-1,
lambda_min, ||D|| and det J along the motion.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..config.schemas import TSMController


def audit_constants(ctl: Any) -> tuple[bool, float]:
    """(the task includes e^a, delta = 1 - 1/c of (3.4)): a controller other than the TSM is audited on the
    extended task with the TSM's default c."""
    with_obj = not (isinstance(ctl, TSMController) and not ctl.objective)
    return with_obj, 1.0 - 1.0 / (ctl.c if isinstance(ctl, TSMController) else TSMController().c)


def paired_with_bounds(q: np.ndarray, qd: np.ndarray, q_init, q_rest, b: Any, with_obj: bool, delta: float,
                       J: np.ndarray, J_hat: np.ndarray, norm_dJ: np.ndarray, Minv: np.ndarray,
                       lambda_min: np.ndarray, norm_D: np.ndarray, det_J: np.ndarray) -> dict[str, np.ndarray]:
    """Per-sample diagnostics keyed by the names of ``contract.DIAGNOSTICS`` (in its order), from the quantities along
    the motion (J, J_hat (N, nt, n); Minv (N, n, n); the rest (N,)) and the Bounds record ``b``: (2.13), (2.15),
    (3.3), (3.4), alpha_0 of (2.4)."""
    n_s = q.shape[0]
    r = np.linalg.norm(q - np.asarray(q_rest, float), axis=1)
    norm_J = np.linalg.norm(J, axis=(1, 2))
    nqd = np.linalg.norm(qd, axis=1)
    dbar = b.dbar
    return {
        "norm_J": norm_J,
        "norm_J_bound": b.c3 + b.c4 * r if with_obj else np.full(n_s, b.c3),
        "norm_dJ": norm_dJ,
        "norm_dJ_bound": b.c5 + b.c6 * r if with_obj else np.full(n_s, b.c5),
        "norm_Minv": np.linalg.norm(Minv, axis=(1, 2)),
        "Lambda_max": np.full(n_s, b.Lambda_max),
        "lambda_min": lambda_min,
        "a": np.full(n_s, b.a),
        "norm_J_err": np.linalg.norm(J_hat - J, axis=(1, 2)),
        "norm_J_err_bound": b.a * delta / (b.Lambda_max * norm_J),
        "norm_D": norm_D,
        # alpha_0 of (2.4), vectorised
        "alpha0": dbar[0] * np.linalg.norm(q - np.asarray(q_init, float), axis=1) + dbar[1] * nqd + dbar[2]
        + dbar[3] * np.exp(-dbar[4] * nqd**2),
        "det_J": det_J,
    }
