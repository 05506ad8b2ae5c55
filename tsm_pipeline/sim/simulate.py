"""``simulate(config)``: validate a run, compile it to parameter records, run the loop, wrap the result."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..config.schemas import NoNoise, RunConfig, WhiteNoise, as_config
from ..model.records import STATUS_NAMES, STATUS_REASONS, Noise, Recording
from .compile import compile_config, compiled_law
from .loop import simulate_loop
from .noise import noise_paths
from .result import SimulationResult


def simulate(config: RunConfig | dict[str, Any]) -> SimulationResult:
    """Simulate one closed-loop run.

    Parameters
    ----------
    config : RunConfig or dict
        The run; a dict is validated into a RunConfig first.

    Returns
    -------
    SimulationResult
        Recorded time series (see its docstring for shapes), status and metrics.
    """
    cfg = as_config(config)
    run = compile_config(cfg)
    sim = run.sim
    ne, ns = run.needs.nt, run.needs.ns  # the columns of e_hat and s
    noise = cfg.uncertainty.noise
    if isinstance(noise, NoNoise):
        eta_q, eta_e = np.zeros((1, 3)), np.zeros((1, 3))
    else:
        level = noise.std if isinstance(noise, WhiteNoise) else noise.scale
        eta_q, eta_e = noise_paths(noise.kind, level, sim.n_steps, cfg.simulation.control_period, (3, ne),
                                   cfg.simulation.seed)
    n_rec = sim.n_steps // sim.record_every + 1
    rec = Recording(
        t=np.zeros(n_rec), q=np.zeros((n_rec, 3)), qd=np.zeros((n_rec, 3)), v=np.zeros((n_rec, 3)),
        e=np.zeros((n_rec, 3)), e_hat=np.zeros((n_rec, ne)), s=np.zeros((n_rec, ns)), A=np.zeros(n_rec),
        v_peak=np.zeros(n_rec), cum=np.zeros((n_rec, 3)), v_cmd=np.zeros((n_rec, 3)),
    )
    law = compiled_law(cfg)
    start = time.perf_counter()
    status, n_done, t_stop = simulate_loop(law, run, Noise(eta_q, eta_e), rec)
    wall = time.perf_counter() - start
    return SimulationResult(
        config=cfg,
        status=STATUS_NAMES[int(status)],
        reason=STATUS_REASONS.get(int(status)),
        t_stop=float(t_stop),
        wall_time=wall,
        steps=int(round(t_stop / cfg.simulation.control_period)),
        **{key: value[:n_done] for key, value in rec._asdict().items()},
    )
