"""Compiled micro-benchmarks that split the cost of one control step into plant and the rest."""

from __future__ import annotations

import time

from numba import njit

from tsm_pipeline.model import serial
from tsm_pipeline.model.dynamics import gravity, rk4_step


@njit  # not cached: numba would not see a change of the rk4_step it inlines (tsm_pipeline/_jit_cache.py)
def plant_only(q, qd, v, Y, d, q_init, h, n_steps):
    """n_steps RK4 steps of the plant (4 evaluations of (2.1) each) under a constant torque."""
    for _ in range(n_steps):
        q, qd = rk4_step(q, qd, v, Y, d, q_init, h)
    return q[0] + qd[0]


def plant_steps(model, n_steps: int) -> tuple[float, float]:
    """(wall, CPU) seconds of n_steps RK4 plant steps with the model's true Y and friction, v = G(q(0))."""
    v = tuple(gravity(model.q_init, model.Y))  # holds the arm near q(0), as the controllers do
    t0, c0 = time.perf_counter(), time.process_time()
    plant_only(model.q_init, model.qd_init, v, model.Y, model.d, model.q_init, 1e-5, n_steps)
    return time.perf_counter() - t0, time.process_time() - c0


@njit(_nrt=False)  # as the generic loop runs it (model.jit.borrowing_entry); not cached, as plant_only
def serial_plant_only(chain, data, q, qd, tau, d, q_init, h, n_steps):
    """n_steps RK4 steps of a serial chain's plant (2.1) with the friction (2.3) (``model.serial.rk4_step``)."""
    for _ in range(n_steps):
        serial.rk4_step(chain, data, q, qd, tau, h, serial.friction, (d, q_init))
    return q[0] + qd[0]
