"""Theorem 1's hypotheses as pairs of diagnostics (a quantity and its bound), and how often each fails.

``diagnostics.assumption_diagnostics`` computes the diagnostics along a motion; this module only reads
them, so the report uses it without importing the compiled core.
"""

from __future__ import annotations

import numpy as np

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
