"""``simulate(config)``: validate a run, compile it to parameter records, run the loop, wrap the result."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..config.schemas import PaperArm, RunConfig, as_config
from ..config.series import layout, row_width
from ..model.records import STATUS_NAMES, STATUS_REASONS, Noise
from .compile import compile_config, compiled_law
from .loop import simulate_loop
from .noise import run_noise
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
    if not isinstance(cfg.robot, PaperArm):  # the generic core (the paper's arm keeps its closed form)
        from .serial_run import simulate_generic

        return simulate_generic(cfg)
    run = compile_config(cfg)
    sim = run.sim
    ne, ns = run.needs.nt, run.needs.ns  # the columns of e_hat and s
    eta_q, eta_e = run_noise(cfg, (3, ne))
    n = cfg.robot.n
    rec = np.zeros((sim.n_steps // sim.record_every + 1, row_width(n)))
    law = compiled_law(cfg)
    start = time.perf_counter()
    status, n_done, t_stop = simulate_loop(law, run, Noise(eta_q, eta_e), rec)
    wall = time.perf_counter() - start
    columns = layout(n, {"seen_task": ne, "shown_s": ns})
    return SimulationResult(
        config=cfg,
        series={name: np.ascontiguousarray(rec[:n_done, where]) for name, where in columns.items()},
        status=STATUS_NAMES[int(status)],
        reason=STATUS_REASONS.get(int(status)),
        t_stop=float(t_stop),
        wall_time=wall,
        steps=int(round(t_stop / cfg.simulation.control_period)),
    )
