"""Continuous-time reference of the closed loop that ``sim.loop.simulate_loop`` discretises.

The fixed-step simulator holds the control v over each control period (zero-order hold),
integrates the plant (2.1) with RK4, the integral term of s (3.10) by forward Euler and the
Levant differentiators (3.27)-(3.28) by explicit Euler. Here the SAME closed loop is one ODE

    x = (q, qd, int_s, y0, y1, z0, z1),   dx/dt = F(t, x)

with the controller evaluated continuously inside F (no hold), and is handed to an adaptive
integrator (``scipy.integrate.solve_ivp``). F is assembled from the core's model and control-law
kernels (``desired_motion``, ``extended_kinematics``, the controller's compiled law, ``accel``,
``levant_step``, ``bound_E``) and the parameter records of ``compile.compile_config``, so it is the same
model, controller and bounds; it shares none of the loop's step code (sensors, hold, Euler integral,
recording), so only the time discretisation differs:

    q'     = qd
    qd'    = M^-1 (v - C qd - G - D)                              (2.1), (2.3)
    int_s' = w = lambda0 sig(e)^alpha1 + lambda1 sig(e')^alpha2   (3.10)      [the controller's state: TSM]
    y0', y1', z0', z1' of (3.27)-(3.28), L = Lambda_max (||v|| + E)            [velocities: differentiator]
                                      (z0, z1 for the controllers that read the task-space sensor, Needs.task_sensor)

It is used by ``tests/test_solve_ivp_crosscheck.py`` (the fixed-step simulator converges to it as
the step shrinks) and by ``benchmarks/bench_sim.py`` (the cost of a naive adaptive integration).
Noise-free runs only: a measurement-noise path is defined on the control grid, not in continuous time.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from ..config.schemas import RunConfig, as_config
from ..control.differentiator import levant_step
from ..control.tsm import Seen
from ..controllers.base import Needs
from ..model.bounds import bound_E
from ..model.dynamics import accel
from ..model.kinematics import extended_kinematics, link_trig
from ..model.records import Run, vec
from ..model.trajectories import desired_motion
from ..model.vec3 import norm3
from .compile import compile_config, compiled_law


@dataclass(frozen=True)
class StateLayout:
    """Slices of the ODE state x: q, qd (3 each), the controller's state (the integral of s: n_state), y0, y1 (3),
    z0, z1 (nt)."""

    q: slice
    qd: slice
    integral: slice
    y0: slice
    y1: slice
    z0: slice
    z1: slice
    size: int


def state_layout(needs: Needs, differentiator: bool) -> StateLayout:
    """Layout of x for what a controller needs (``controllers.base.Needs``) and whether it differentiates."""
    ni = needs.n_state  # the controller's own state (the integral of s)
    ny = 3 if differentiator else 0
    nz = needs.nt if differentiator and needs.task_sensor else 0  # the e differentiator of the task-sensing ones
    edges = np.cumsum([0, 3, 3, ni, ny, ny, nz, nz])
    s = [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:], strict=True)]
    return StateLayout(*s, size=int(edges[-1]))


def make_closed_loop(run: Run, law: Any) -> tuple[Any, np.ndarray, StateLayout]:
    """The closed-loop vector field F(t, x), its initial state x(0) and the state layout.

    Parameters
    ----------
    run : Run
        The parameter records of ``compile.compile_config``. ``Sim`` is only checked for noise
        (the horizon is the caller's).
    law : the controller's compiled law (``compile.compiled_law``), the one the loop calls.

    Returns
    -------
    rhs : callable ``rhs(t, x) -> dx/dt``, x of shape (size,)
    x0 : (size,) initial state, as the simulator's k = 0 step initialises it
    layout : StateLayout
    """
    m, bnd, dif, sim = run.model, run.bounds, run.diff, run.sim
    if sim.noise:
        raise ValueError("the continuous-time reference is defined for noise-free runs only")
    nt = run.needs.nt
    lay = state_layout(run.needs, dif.enabled)
    use_est = bool(dif.enabled and dif.use_estimates)
    scratch = np.empty((3, 3, 3))

    def task(x) -> tuple[float, float, float]:
        """A task vector of nt components as the kernels' 3-tuple (0 for e^a without the objective)."""
        return float(x[0]), float(x[1]), float(x[2]) if nt == 3 else 0.0

    def padded(x) -> tuple[float, float, float]:
        """The controller's state (at most 3 components) as the kernels' 3-tuple, zeros appended."""
        return tuple(float(v) for v in x) + (0.0,) * (3 - len(x))

    def true_task(t, q, qd):
        """p_d and its derivatives, the true task error e = f(q, X) - (p_d, 0) and its rate.

        The task-space sensor of docs/interpretation.md.
        """
        pt = desired_motion(m.traj_kind, m.traj_params, t)
        f, J = extended_kinematics(link_trig(q), q, m.X, m.objective, True)
        e = np.array([f[0] - pt[0][0], f[1] - pt[0][1], f[2]])
        ed = np.array(J) @ np.array(qd)
        ed[:2] -= pt[1]
        return pt, e, ed

    def rhs(t, x):
        q, qd = vec(x[lay.q]), vec(x[lay.qd])
        pt, e_true, ed_true = true_task(t, q, qd)
        # what the controller sees (as in simulate_loop)
        q_used = vec(x[lay.y0]) if use_est else q
        qd_used = vec(x[lay.y1]) if dif.enabled else qd
        seen = Seen(q_used, qd_used, task(x[lay.z0] if use_est else e_true),
                    task(x[lay.z1] if dif.enabled else ed_true))
        trig = link_trig(q_used)
        dx = np.empty_like(x)
        v, rate, _, _ = law(trig, seen, pt, padded(x[lay.integral]), m, bnd, run.ctl, scratch)
        dx[lay.integral] = rate[: lay.integral.stop - lay.integral.start]  # d/dt of the integral term of (3.10)
        # plant (2.1) under the continuously evaluated torque
        dx[lay.q] = qd
        dx[lay.qd] = accel(q, qd, v, m.Y, m.d, m.q_init)
        if dif.enabled:
            # (3.27)-(3.28): one Euler step of unit length from x is the vector field at x
            L = bnd.Lambda_max * (norm3(v) + bound_E(q_used, qd_used, m.q_init, bnd))
            _levant_rate(x[lay.y0], x[lay.y1], q, L, dif.l0q, dif.l1q, dx[lay.y0], dx[lay.y1])
            if run.needs.task_sensor:
                _levant_rate(x[lay.z0], x[lay.z1], task(e_true), L, dif.l0e, dif.l1e, dx[lay.z0], dx[lay.z1])
        return dx

    x0 = np.zeros(lay.size)
    x0[lay.q], x0[lay.qd] = m.q_init, m.qd_init
    if dif.enabled:
        _, e0, ed0 = true_task(0.0, m.q_init, m.qd_init)
        x0[lay.y0] = m.q_init
        x0[lay.y1] = 0.0 if dif.zero_init else m.qd_init
        x0[lay.z0] = e0[: lay.z0.stop - lay.z0.start]
        x0[lay.z1] = 0.0 if dif.zero_init else ed0[: lay.z1.stop - lay.z1.start]
    return rhs, x0, lay


def _levant_rate(y0, y1, f, L, lam0, lam1, out0, out1):
    """(y0', y1') of (3.27) from the core's Euler step: levant_step with h = 1 advances by the rate."""
    n = y0.shape[0]
    a, b = (tuple(float(v) for v in y) + (0.0,) * (3 - n) for y in (y0, y1))
    a1, b1 = levant_step(a, b, tuple(float(v) for v in f[:n]) + (0.0,) * (3 - n), L, lam0, lam1, 1.0)
    out0[:] = np.array(a1[:n]) - y0
    out1[:] = np.array(b1[:n]) - y1


@dataclass(frozen=True)
class ReferenceSolution:
    """Result of ``solve_reference``.

    t : (K,) output times [s]; q, qd : (K, 3) joint positions [rad] and velocities [rad/s];
    x : (K, size) full ODE state (layout in ``layout``); nfev : RHS evaluations;
    wall_time : seconds in ``solve_ivp``; success, message : of the solver;
    t_reached : the horizon, or, when ``max_nfev`` stopped the solver, the furthest time it
    evaluated (the end of its latest step, accepted or not) [s]; t, q, qd, x then hold only the
    stage state there.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    x: np.ndarray
    layout: StateLayout
    nfev: int
    wall_time: float
    success: bool
    message: str
    t_reached: float


def solve_reference(config: RunConfig | dict, t_final: float | None = None, t_eval=None, method: str = "RK45",
                    rtol: float = 1e-6, atol: float = 1e-9, max_nfev: int | None = None,
                    **solver_options) -> ReferenceSolution:
    """Integrate the continuous-time closed loop of ``config`` over [0, t_final] with ``solve_ivp``.

    Parameters
    ----------
    config : RunConfig or dict
        The run (noise-free). Its ``simulation`` section is ignored except for the noise check.
    t_final : float, optional
        Horizon [s]; default ``config.simulation.t_final``.
    t_eval : array_like, optional
        Output times [s]; default the integrator's own steps.
    method, rtol, atol, solver_options
        Passed to ``scipy.integrate.solve_ivp``.
    max_nfev : int, optional
        Stop after this many RHS evaluations. An adaptive explicit method crawls on a sliding mode
        (the unit-vector switching of (3.12), the differentiators' sign(y0 - q)), so a budget keeps
        a naive integration from running for hours; the result then says how far it got.
    """
    cfg = as_config(config)
    rhs, x0, lay = make_closed_loop(compile_config(cfg), compiled_law(cfg))
    T = float(cfg.simulation.t_final if t_final is None else t_final)
    count = [0]
    last = [0.0, x0]

    def counted(t, x):
        count[0] += 1
        if max_nfev is not None and count[0] > max_nfev:
            raise _BudgetExhausted
        if t >= last[0]:  # the furthest point evaluated: for RK45 the FSAL stage of the latest step
            last[0], last[1] = t, x
        return rhs(t, x)

    start = time.perf_counter()
    try:
        sol = solve_ivp(counted, (0.0, T), x0, method=method, t_eval=t_eval, rtol=rtol, atol=atol,
                        **solver_options)
    except _BudgetExhausted:
        wall = time.perf_counter() - start
        x = np.asarray(last[1])[None, :]
        return ReferenceSolution(
            t=np.array([last[0]]), q=x[:, lay.q], qd=x[:, lay.qd], x=x, layout=lay, nfev=count[0] - 1,
            wall_time=wall, success=False, message=f"stopped after max_nfev = {max_nfev} RHS evaluations",
            t_reached=float(last[0]),
        )
    wall = time.perf_counter() - start
    return ReferenceSolution(
        t=sol.t, q=sol.y[lay.q].T, qd=sol.y[lay.qd].T, x=sol.y.T, layout=lay, nfev=int(sol.nfev),
        wall_time=wall, success=bool(sol.success), message=str(sol.message),
        t_reached=float(sol.t[-1]) if sol.t.size else 0.0,
    )


class _BudgetExhausted(Exception):
    """Raised inside the RHS when ``max_nfev`` is reached."""
