"""Measurement noise paths eta_q, eta_e at the control rate, seeded and reproducible (docs/interpretation.md).

The q and e channels are independent; one seed drives both. Paths are drawn with NumPy's
``default_rng`` outside the compiled loop, so compiled and uncompiled runs see the same numbers.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def noise_paths(kind: str, level: float, n_steps: int, h: float, dims: tuple[int, int], seed: int
                ) -> tuple[np.ndarray, np.ndarray]:
    """(eta_q, eta_e) of shapes (n_steps + 1, dims[0]) and (n_steps + 1, dims[1]).

    kind ``wiener``: eta_{k+1} = eta_k + level sqrt(t_k) sqrt(h) xi_k, eta_0 = 0 (Wiener increments);
    ``literal``: the same with h in place of sqrt(h), as printed; ``white``: eta_k = level xi_k.
    """
    rng = np.random.default_rng(seed)
    out = []
    for dim in dims:
        xi = rng.standard_normal((n_steps + 1, dim))
        if kind == "white":
            out.append(level * xi)
            continue
        t = np.arange(n_steps + 1)[:, None] * h
        step = np.sqrt(h) if kind == "wiener" else h
        incr = level * np.sqrt(t) * step * xi
        eta = np.zeros_like(incr)
        np.cumsum(incr[:-1], axis=0, out=eta[1:])
        out.append(eta)
    return out[0], out[1]


def run_noise(cfg: Any, dims: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """(eta_q, eta_e) of a RunConfig's ``uncertainty.noise`` at its control rate from ``simulation.seed``, for dims =
    (the joints, the task dimension the controller sees); without noise two (1, dim) zero arrays (never read)."""
    noise, s = cfg.uncertainty.noise, cfg.simulation
    if noise.kind == "none":
        return np.zeros((1, dims[0])), np.zeros((1, dims[1]))
    level = noise.std if noise.kind == "white" else noise.scale
    return noise_paths(noise.kind, level, s.n_steps, s.control_period, dims, s.seed)
