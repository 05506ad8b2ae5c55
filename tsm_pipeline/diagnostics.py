"""The hypotheses of Theorem 1 evaluated along a recorded motion, instead of assumed (NOTES.md).

Each quantity is paired with the bound the controller was given:

- ||J||_F and ||dJ/dq||_F (true kinematics) against c3 + c4 ||q - q_rest|| and c5 + c6 ||q - q_rest|| (2.15);
- ||M^-1||_F against Lambda_max (2.13);
- lambda_min(J_hat M^-1 J_hat^T) against a (3.3);
- ||J_hat - J||_F against a delta / (Lambda_max ||J||_F) (3.4), delta = 1 - 1/c, the largest delta
  that Theorem 1's c > 1/(1 - delta) admits. ||J||_F is the true norm, not its max over [X_l, X_u]:
  that makes the right side larger, so a violation found here is a violation of (3.4);
- ||D|| against alpha_0 (2.2)-(2.4);
- det J of the true extended Jacobian (singularities of the extended task).

J is the task Jacobian of the run: the extended one, or j when the TSM controller runs without A.
"""

from __future__ import annotations

import numpy as np

from .api import bounds_params, friction_vector, model_params, true_regressor
from .bounds import alpha0
from .dynamics import friction, mass_matrix
from .kinematics import extended_jacobian, extended_jacobian_dq, jacobian, jacobian_dq
from .schemas import RunConfig, TSMController


def assumption_diagnostics(cfg: RunConfig, t: np.ndarray, q: np.ndarray, qd: np.ndarray) -> dict[str, np.ndarray]:
    """Per-sample diagnostics, each (N,), keyed ``<quantity>`` and ``<quantity>_bound``."""
    m = model_params(cfg)
    b = bounds_params(cfg)
    Y = true_regressor(cfg)
    d = friction_vector(cfg)
    ctl = cfg.controller
    with_obj = not (isinstance(ctl, TSMController) and not ctl.objective)
    c_gain = ctl.c if isinstance(ctl, TSMController) else TSMController().c
    delta = 1.0 - 1.0 / c_gain
    n_s = t.shape[0]
    out = {k: np.empty(n_s) for k in (
        "norm_J", "norm_J_bound", "norm_dJ", "norm_dJ_bound", "norm_Minv", "lambda_min", "norm_J_err",
        "norm_J_err_bound", "norm_D", "alpha0", "det_J",
    )}
    args = (m.q_rest, m.cK, m.normalized)
    for i in range(n_s):
        qi, qdi = q[i], qd[i]
        J_ext = extended_jacobian(qi, m.X, *args)
        if with_obj:
            J, J_hat, dJ = J_ext, extended_jacobian(qi, m.X_hat, *args), extended_jacobian_dq(qi, m.X, *args)
        else:
            J, J_hat, dJ = jacobian(qi, m.X), jacobian(qi, m.X_hat), jacobian_dq(qi, m.X)
        Minv = np.linalg.inv(mass_matrix(qi, Y))  # explicit inverse wanted: its norm is the diagnostic
        r = np.linalg.norm(qi - m.q_rest)
        nJ = np.linalg.norm(J)
        out["norm_J"][i] = nJ
        out["norm_J_bound"][i] = b.c3 + b.c4 * r if with_obj else b.c3
        out["norm_dJ"][i] = np.linalg.norm(dJ)
        out["norm_dJ_bound"][i] = b.c5 + b.c6 * r if with_obj else b.c5
        out["norm_Minv"][i] = np.linalg.norm(Minv)
        out["lambda_min"][i] = np.linalg.eigvalsh(J_hat @ Minv @ J_hat.T)[0]
        out["norm_J_err"][i] = np.linalg.norm(J_hat - J)
        out["norm_J_err_bound"][i] = b.a * delta / (b.Lambda_max * nJ)
        out["norm_D"][i] = np.linalg.norm(friction(qi, qdi, m.q_init, d))
        out["alpha0"][i] = alpha0(qi, qdi, m.q_init, b.dbar)
        out["det_J"][i] = np.linalg.det(J_ext)
    out["Lambda_max"] = np.full(n_s, b.Lambda_max)
    out["a"] = np.full(n_s, b.a)
    return out


# (quantity, bound, sense): sense "le" means the hypothesis is quantity <= bound.
HYPOTHESES = [
    ("norm_J", "norm_J_bound", "le", "(2.15) ||J||_F <= c3 + c4 ||q - q_rest||"),
    ("norm_dJ", "norm_dJ_bound", "le", "(2.15) ||dJ/dq||_F <= c5 + c6 ||q - q_rest||"),
    ("norm_Minv", "Lambda_max", "le", "(2.13) ||M^-1||_F <= Lambda_max"),
    ("lambda_min", "a", "ge", "(3.3) lambda_min(J_hat M^-1 J_hat^T) >= a"),
    ("norm_J_err", "norm_J_err_bound", "le", "(3.4) ||J_hat - J||_F <= a delta / (Lambda_max ||J||_F)"),
    ("norm_D", "alpha0", "le", "(2.2) ||D|| <= alpha_0"),
]


def hypothesis_table(t: np.ndarray, diag: dict[str, np.ndarray]) -> list[dict]:
    """For each hypothesis: holds (all samples), worst margin (bound - quantity, signed so < 0 is a violation), when."""
    rows = []
    for qty, bnd, sense, label in HYPOTHESES:
        margin = diag[bnd] - diag[qty] if sense == "le" else diag[qty] - diag[bnd]
        k = int(np.argmin(margin))
        rows.append({
            "hypothesis": label, "holds": bool(margin.min() >= 0), "worst_margin": float(margin[k]),
            "worst_relative": float(margin[k] / max(abs(diag[bnd][k]), 1e-300)), "at_t": float(t[k]),
            "fraction_violated": float(np.mean(margin < 0)),
        })
    return rows
