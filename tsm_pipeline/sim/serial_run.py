"""One run of a controller on a serial chain (``sim.serial_loop``): its records, from arrays or a RunConfig.

- ``serial_run(chain, X_hat, ...)`` builds the ``SerialRun`` of a chain of any n > m from arrays (a planar chain's
  X_hat, or the estimated chain itself), for any task space of ``model.extended``;
- ``serial_run_from_config(cfg)`` the one of a RunConfig of a planar arm or of the paper's arm with ``dynamics:
  {kind: physical}`` (the generic 3R beside the closed form, same parameters), with its noise paths,
  differentiators and hardware effects; what the generic loop does not cover yet is refused with the field to
  change;
- ``simulate_serial(run)`` allocates the workspace and the recording, runs the compiled loop and returns
  a ``SerialResult`` with the metrics of ``sim.metrics``.
"""

from __future__ import annotations

import math
import time
from collections import namedtuple
from types import SimpleNamespace
from typing import Any

import numpy as np

from ..config.schemas import NoNoise, PaperArm, RunConfig, as_config
from ..config.series import SERIES
from ..controllers.registry import declaration, declarations
from ..controllers.tsm import Tsm, record
from ..model import serial as se
from ..model.chain import Chain, chain_data, friction_coefficients
from ..model.extended import (
    PLANAR_POSITION,
    SPATIAL_POSITION,
    TASK_POSITIONS,
    basic_joints,
    extended_task,
    task_data,
    task_objective,
)
from ..model.records import STATUS_NAMES, STATUS_REASONS, Bounds, Diff, Hardware, vec
from ..model.trajectories import N_PARAMS
from .arm_chain import controller_chain, hat_chain, model_chain, true_chain
from .compile import (
    bounds_as_values,
    bounds_params,
    diff_params,
    hardware_params,
    model_params,
    q_rest,
    run_objective,
    task_space,
    task_trajectory,
)
from .metrics import run_metrics
from .noise import run_noise
from .result import SimulationResult
from .serial_loop import SerialRecording, SerialRun, SerialWork, serial_loop_for

SerialResult = namedtuple("SerialResult", ["status", "t_stop", "steps", "recording", "metrics"])


def nominal_input_gain(chain: Chain, chain_hat: Chain, objective, q0, with_objective: bool, delay: int = 0) -> float:
    """b of the implicit switching, ``controllers.tsm.nominal_input_gain`` over n joints, Eqs (3.3), (3.23).

    lambda_max of the symmetric part of J_hat M_hat^-1 J_hat^T at q(0) times (d+1)^(d+1)/d^d, with M_hat of
    ``chain`` (the model chain: the true one, or the inertial estimate's) and J_hat of ``chain_hat``.
    """
    q0 = np.asarray(q0, float)
    J_hat = extended_task(chain_hat, q0, objective.q_rest, objective.cK, objective.normalized,
                          space=objective.space, basic=objective.basic).J
    J_hat = J_hat[: chain.n if with_objective else objective.m]
    G = J_hat @ np.linalg.solve(se.mass_matrix(chain, q0), J_hat.T)
    return float(np.linalg.eigvalsh(0.5 * (G + G.T)).max()) * (delay + 1) ** (delay + 1) / delay**delay


def serial_run(chain: Chain, X_hat, ctl: Tsm, bounds: Bounds, *, q0, qd0=None, q_rest=None, cK=0.05,
               normalized: bool = True, friction=(2.0, 2.0, 5.0, 2.0, 0.2), trajectory=(0, (0.4, 0.4, 0.15, 1.0, 0.0)),
               t_final: float = 9.0, dt: float = 1e-5, control_period: float = 1e-5, record_period: float = 1e-3,
               max_joint_speed: float = 1e3, nt: int | None = None, ns: int | None = None, chain_m: Chain | None = None,
               task_sensor: bool = True, diff: Diff | None = None, hardware: Hardware | None = None,
               noise: tuple[np.ndarray, np.ndarray] | None = None, space: int = PLANAR_POSITION,
               chain_hat: Chain | None = None, basic=None) -> SerialRun:
    """The SerialRun of a chain: the controller's record ``ctl``, ``bounds``, and the rest as arrays.

    X_hat the link lengths of the controller's kinematics of a planar chain [m] (``hat_chain``), or ``chain_hat``
    the estimated chain itself (X_hat None); q0, qd0 (default 0), q_rest (default q0) [rad]; cK = c_A K_A, one or n
    values; ``friction`` d0..d4 of (2.3), (5,) or (5, n); ``trajectory`` = (kind, params) of ``model.trajectories``
    (default: the paper's circle (4.6)); the time grid in s as ``simulation:``; ``space`` the task space of
    ``model.extended`` (m = its dimension) and ``basic`` the basic joints of its reduced-gradient basis (default:
    ``basic_joints`` at q0); ``nt`` the task dimension of the e the controller sees (default: a Tsm
    record's, n with the objective, else m), ``ns`` the components of its s (default nt); ``chain_m`` its model
    chain (default: the true one); ``task_sensor``, ``diff`` (default: exact velocities), ``hardware`` (default:
    none, ``limit`` (n,)) and ``noise`` = (eta_q (n_steps + 1, n), eta_e (n_steps + 1, nt)) (default: none) as
    ``sim.serial_loop.SerialRun``.
    """
    n = chain.n
    q0 = np.ascontiguousarray(q0, dtype=float)
    if q0.shape != (n,):
        raise ValueError(f"q0 needs {n} entries, one per joint (n = {n}), got {q0.shape[0]}")
    basic = basic_joints(chain, q0, space) if basic is None else basic
    objective = task_objective(q0 if q_rest is None else q_rest, cK, normalized, space, basic)
    qd0 = np.zeros(n) if qd0 is None else np.ascontiguousarray(qd0, dtype=float)
    kind, params = trajectory
    substeps, n_steps = round(control_period / dt), round(t_final / control_period)
    if n < objective.m + 1:
        raise ValueError(f"a task of dimension m = {objective.m} needs n >= {objective.m + 1} joints, got n = {n}")
    nt = int(nt if nt is not None else (n if ctl.with_objective else objective.m))
    hardware = hardware or Hardware(q_res=0.0, p_res=0.0, limited=False, limit=np.zeros(n), delay=0)
    eta_q, eta_e = noise if noise is not None else (np.zeros((1, n)), np.zeros((1, nt)))
    if eta_q.shape[1] != n or eta_e.shape[1] != nt or (noise is not None and len(eta_q) < n_steps + 1):
        raise ValueError(f"noise needs eta_q ({n_steps + 1}, {n}) and eta_e ({n_steps + 1}, {nt}), got "
                         f"{eta_q.shape} and {eta_e.shape}")
    return SerialRun(
        chain=chain, chain_hat=hat_chain(chain, X_hat) if chain_hat is None else chain_hat, objective=objective,
        d=friction_coefficients(friction, n), q_init=q0, qd_init=qd0, traj_kind=int(kind),
        traj_params=vec(np.pad(np.asarray(params, float), (0, N_PARAMS - len(params)))), bounds=bounds, ctl=ctl,
        nt=nt, n_steps=int(n_steps), substeps=int(substeps), h=float(dt), record_every=round(record_period /
                                                                                             control_period),
        max_speed=float(max_joint_speed), chain_m=chain if chain_m is None else chain_m,
        ns=int(nt if ns is None else ns), task_sensor=bool(task_sensor), diff=diff or EXACT_VELOCITIES,
        hardware=hardware._replace(limit=np.ascontiguousarray(hardware.limit, dtype=float)),
        noisy=noise is not None, eta_q=np.ascontiguousarray(eta_q), eta_e=np.ascontiguousarray(eta_e),
    )


# The differentiators off: the controller sees the true velocities (velocities: exact).
EXACT_VELOCITIES = Diff(enabled=False, use_estimates=False, l0q=1.1, l1q=1.4, l0e=1.1, l1e=1.4, zero_init=False,
                        scheme=0)


def generic_kinds() -> tuple[str, ...]:
    """The controller kinds that run on the generic core (their declaration has a ``serial_law``)."""
    return tuple(d.kind for d in declarations() if d.serial_law is not None)


def serial_run_from_config(config: RunConfig | dict[str, Any]) -> tuple[SerialRun, RunConfig]:
    """The SerialRun of a run on the generic core (a planar arm, or the paper's arm given by its physical
    parameters), and the validated config. What the generic loop does not cover yet is refused, naming the field."""
    cfg = as_config(config)
    ctl = cfg.controller
    decl = declaration(ctl.kind)
    refused = [
        (decl.serial_law is None, f"controller.kind = {ctl.kind!r}: the generic loop runs "
         f"{', '.join(generic_kinds())} (the other controllers run on the paper's arm)"),
        (ctl.kind == "zergeroglu" and task_space(cfg) not in (PLANAR_POSITION, SPATIAL_POSITION), "task: (4.5) on "
         "the generic core tracks a position task only (x, y on a planar arm, x, y, z on a spatial one), not a pose; "
         "use task: {kind: position}"),
        (ctl.kind != "tsm" and cfg.uncertainty.Y_hat is not None, "uncertainty.Y_hat: the baselines on the "
         "generic core take their model from link parameters, which the paper arm's regressor estimate does not "
         "give; omit it (a planar arm's inertial estimate is uncertainty.inertial_error)"),
    ]
    problems = [why for bad, why in refused if bad]
    if problems:
        raise ValueError("this run is outside the generic loop: " + "; ".join(problems))
    s = cfg.simulation
    chain, d = true_chain(cfg)
    chain_m = model_chain(cfg, chain, getattr(ctl, "kinematics", "estimated") == "exact")
    n = chain.n
    m, _ = cfg.task_dimensions
    needs = decl.needs(ctl)
    nt, ns = _over_n(needs.nt, n, m), _over_n(needs.ns, n, m)
    ctl_record = _tsm_record(cfg, chain, chain_m) if ctl.kind == "tsm" else decl.record(bounds_as_values(cfg),
                                                                                        _NO_MODEL)
    # the controller's kinematics: X_hat (a URDF arm's estimated chain), or the true ones for (4.5) with kinematics:
    # exact
    chain_hat = controller_chain(cfg, chain, getattr(ctl, "kinematics", "estimated") == "exact")
    noisy = not isinstance(cfg.uncertainty.noise, NoNoise)
    hw = hardware_params(cfg)
    run = serial_run(
        chain, None, ctl_record, bounds_params(cfg), q0=cfg.robot.q_init,
        qd0=cfg.robot.qd_init, q_rest=q_rest(cfg), cK=cfg.objective.c_A * np.array(cfg.objective.K_A, float),
        normalized=cfg.objective.null_space == "normalized", friction=d,
        trajectory=task_trajectory(cfg, chain), t_final=s.t_final, dt=s.dt, control_period=s.control_period,
        record_period=s.record_period, max_joint_speed=s.max_joint_speed, nt=nt, ns=ns, chain_m=chain_m,
        task_sensor=needs.task_sensor, diff=diff_params(cfg), hardware=hw._replace(limit=np.array(hw.limit, float)),
        noise=run_noise(cfg, (n, nt)) if noisy else None, space=task_space(cfg), chain_hat=chain_hat)
    return run, cfg


def _over_n(dim: int, n: int, m: int) -> int:
    """A controller's declared dimension (``Needs.nt``, ``ns``) on an arm of n joints with a task of m rows: the paper
    arm's 3 (the extended task (e^e, e^a), or one per joint) is n; its 2 (e^e) is m."""
    return n if dim == 3 else m if dim == 2 else dim


# The model a baseline's record reads on the paper's arm (its Y_hat, d0, d1, X); the generic core's baselines take
# their model terms from SerialRun.chain_m and d, their kinematics from chain_hat: the record's Y_hat holds NaN and
# its X_model is empty, neither read.
_NO_MODEL = SimpleNamespace(Y=(), d=(math.nan, math.nan), X=(), X_hat=())


def _tsm_record(cfg: RunConfig, chain: Chain, chain_m: Chain) -> Tsm:
    """The Tsm record of the run's controller; for the implicit switching on a planar arm with ``b_nominal: model``,
    b from the generic core (``nominal_input_gain`` with M_hat of ``chain_m``, the inertial estimate's chain, and
    J_hat of the controller's kinematics)."""
    cfg = bounds_as_values(cfg)  # b_nominal: a reads the bounds' a
    ctl = cfg.controller
    if isinstance(cfg.robot, PaperArm):
        return record(cfg, model_params(cfg))
    if ctl.switching != "implicit" or ctl.b_nominal != "model":
        return record(cfg, None)  # the model is read for b_nominal: model only
    obj = run_objective(cfg, chain)
    b = nominal_input_gain(chain_m, controller_chain(cfg, chain), obj, cfg.robot.q_init, ctl.objective,
                           cfg.hardware.delay)
    at_b = cfg.model_copy(update={"controller": ctl.model_copy(update={"b_nominal": b})})
    return record(at_b, None)


def serial_work(run: SerialRun) -> SerialWork:
    """The loop's preallocated workspace."""
    n = run.chain.n
    z = np.zeros
    m = run.objective.m
    return SerialWork(data=chain_data(run.chain), task=task_data(n, m), data_hat=chain_data(run.chain_hat),
                      task_hat=task_data(n, m), q=z(n), qd=z(n), v=z(n), v_prev=z(n), e=z(n), ed=z(n), pdd=z(n),
                      integral=z(n), w=z(n), s=z(n), u=z(n), a=z(n), x=z(n), xd=z(n), e_true=z(n), ed_true=z(n),
                      qm=z(n), em=z(n), q_prev=z(n), e_prev=z(n), y0=z(n), y1=z(n), z0=z(n), z1=z(n), v_app=z(n),
                      pending=z((max(run.hardware.delay, 1), n)))


def serial_recording(run: SerialRun) -> SerialRecording:
    """The recording buffers of a run (``sim.serial_loop.SerialRecording``)."""
    n, k = run.chain.n, run.n_steps // run.record_every + 1
    z = np.zeros
    return SerialRecording(t=z(k), q=z((k, n)), qd=z((k, n)), v=z((k, n)), e=z((k, n)), e_hat=z((k, run.nt)),
                           s=z((k, run.ns)), A=z(k), v_peak=z(k), cum=z((k, 3)), v_cmd=z((k, n)))


def _run_loop(run: SerialRun, kind: str) -> tuple[int, float, SerialRecording]:
    """The compiled loop of the controller ``kind`` on ``run``: (status, stop time, the recorded samples)."""
    rec = serial_recording(run)
    loop = serial_loop_for(declaration(kind).serial_law(), apart=not run.chain.planar)
    status, n_done, t_stop = loop(run, serial_work(run), rec)
    return int(status), float(t_stop), SerialRecording(*(np.ascontiguousarray(a[:n_done]) for a in rec))


def simulate_serial(run: SerialRun, evaluation=None, kind: str = "tsm") -> SerialResult:
    """Run the generic closed loop; metrics of ``sim.metrics.run_metrics`` over the config's ``evaluation`` windows.

    For r > 1 the metric max_abs_ea is the max of ||e^a|| (the r components) instead of |e^a|; max_abs_ee and the
    settling time read the position rows of e^e.
    """
    status, t_stop, rec = _run_loop(run, kind)
    windows = {} if evaluation is None else {"torque_window": evaluation.torque_window,
                                             "error_window": evaluation.error_window,
                                             "threshold": evaluation.settling_threshold}
    task = (run.objective.m, TASK_POSITIONS[run.objective.space])
    metrics = run_metrics(rec.t, rec.e, rec.A, rec.v_peak, rec.cum, **windows, task=task)
    steps = int(round(t_stop / (run.h * run.substeps)))
    return SerialResult(STATUS_NAMES[status], t_stop, steps, rec, metrics)


def simulate_generic(cfg: RunConfig) -> SimulationResult:
    """``simulate`` of a run on the generic core (a planar arm): its SimulationResult, series as ``config.series``."""
    run, cfg = serial_run_from_config(cfg)
    _run_loop(run._replace(n_steps=1), cfg.controller.kind)  # compile (or load) the loop outside the timed call
    start = time.perf_counter()
    status, t_stop, rec = _run_loop(run, cfg.controller.kind)
    wall = time.perf_counter() - start
    series = rec._asdict()
    return SimulationResult(
        config=cfg, series={s.name: series[s.name] for s in SERIES}, status=STATUS_NAMES[status],
        reason=STATUS_REASONS.get(status), t_stop=t_stop, wall_time=wall,
        steps=int(round(t_stop / cfg.simulation.control_period)))
