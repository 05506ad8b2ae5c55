"""Compile a validated ``RunConfig`` into the flat parameter records the compiled loop reads."""

from __future__ import annotations

import numpy as np

from ..config.schemas import (
    Circle,
    JtPdController,
    Lemniscate,
    NoNoise,
    OSCController,
    PhysicalDynamics,
    RunConfig,
    SetPoint,
    TSMController,
    ZergerogluController,
)
from ..control.differentiator import DISCRETIZATIONS
from ..model import trajectories
from ..model.dynamics import mass_matrix, regressor_from_physical
from ..model.kinematics import extended_kinematics, link_trig
from ..model.records import (
    JT_PD,
    OSC,
    TSM,
    ZERGEROGLU,
    Bounds,
    Diff,
    Hardware,
    JtPd,
    Model,
    Objective,
    Osc,
    Run,
    Sim,
    Tsm,
    Zerg,
    vec,
)


def true_regressor(cfg: RunConfig) -> np.ndarray:
    """Y_1..Y_9 of the true plant, from the regressor or the physical description."""
    dyn = cfg.robot.dynamics
    if isinstance(dyn, PhysicalDynamics):
        return regressor_from_physical(dyn.masses, dyn.com, dyn.inertias, cfg.robot.X, dyn.gravity)
    return np.array(dyn.Y, float)


def friction_vector(cfg: RunConfig) -> np.ndarray:
    fr = cfg.uncertainty.friction
    return np.array([fr.d0, fr.d1, fr.d2, fr.d3, fr.d4], float)


def q_rest(cfg: RunConfig) -> np.ndarray:
    return np.array(cfg.objective.q_rest if cfg.objective.q_rest is not None else cfg.robot.q0, float)


def trajectory_params(cfg: RunConfig) -> tuple[int, np.ndarray]:
    tr = cfg.trajectory
    params = np.zeros(5)
    if isinstance(tr, Circle):
        params[:] = (*tr.center, tr.radius, tr.omega, tr.phase)
        return trajectories.CIRCLE, params
    if isinstance(tr, SetPoint):
        params[:2] = tr.point
        return trajectories.SETPOINT, params
    assert isinstance(tr, Lemniscate)
    params[:4] = (*tr.center, tr.a, tr.omega)
    return trajectories.LEMNISCATE, params


def model_params(cfg: RunConfig) -> Model:
    kind, tp = trajectory_params(cfg)
    obj = cfg.objective
    return Model(
        X=vec(cfg.robot.X),
        X_hat=vec(cfg.uncertainty.X_hat),
        Y=vec(true_regressor(cfg)),
        d=vec(friction_vector(cfg)),
        q_init=vec(cfg.robot.q0),
        qd_init=vec(cfg.robot.qd0),
        objective=Objective(q_rest=vec(q_rest(cfg)), cK=vec(obj.c_A * np.array(obj.K_A, float)),
                            normalized=obj.null_space == "normalized"),
        traj_kind=int(kind),
        traj_params=vec(tp),
    )


def bounds_params(cfg: RunConfig) -> Bounds:
    b = cfg.uncertainty.bounds
    f = b.friction
    return Bounds(
        a=float(b.a), Lambda_max=float(b.Lambda_max),
        c1=float(b.c1), c2=float(b.c2), c3=float(b.c3), c4=float(b.c4), c5=float(b.c5), c6=float(b.c6),
        dbar=vec([f.d0_upper, f.d1_upper, f.d2_upper, f.d3_upper, f.d4_lower]),
    )


def nominal_input_gain(cfg: RunConfig) -> float:
    """The nominal b of the TSM's implicit switching (``controller.b_nominal``), docs/servo.md.

    Inside the layer of (3.23) with epsilon_k = h b g_k the law is u_k = -s_k / (h b), so a direction
    of J M^-1 J_hat^T with eigenvalue lambda follows s_(k+1) = s_k - (lambda / b) s_(k-d) + O(h) for
    a computation delay of d control periods (``hardware.delay``). That recursion converges without
    oscillating (the dominant roots of z^(d+1) - z^d + g real and positive) iff
    g = lambda / b <= d^d / (d+1)^(d+1) (1 for d = 0: dead-beat at g = 1; 1/4 for d = 1); for d = 0 it
    oscillates but converges up to g < 2 (the overshoot where lambda > b) and diverges beyond
    (lambda > 2b), which is chattering.

    - ``model`` (default): b = lambda_max (d+1)^(d+1) / d^d, with lambda_max the largest eigenvalue
      of the symmetric part of J_hat M_hat^-1 J_hat^T at q(0), from the estimated kinematics X_hat
      and the best-guess M_hat (``uncertainty.Y_hat``, else the nominal Y): no direction overshoots.
    - ``a``: the bound a of (3.3) (oscillates where lambda > a, chatters where lambda > 2a).
    - a number: itself.

    A larger b widens the layer (epsilon_k grows with b) and slows the slow directions
    (g = lambda_min / b): the error grows about linearly in b.
    """
    ctl = cfg.controller
    assert isinstance(ctl, TSMController)
    if ctl.b_nominal == "a":
        return float(cfg.uncertainty.bounds.a)
    if ctl.b_nominal != "model":
        return float(ctl.b_nominal)
    m = model_params(cfg)
    Y_hat = cfg.uncertainty.Y_hat
    Y = np.array(Y_hat[:9] if Y_hat is not None else m.Y, float)
    _, J_hat = extended_kinematics(link_trig(m.q_init), m.q_init, m.X_hat, m.objective, ctl.objective)
    J_hat = np.array(J_hat)[: 3 if ctl.objective else 2]
    G = J_hat @ np.linalg.solve(mass_matrix(np.array(m.q_init), Y), J_hat.T)
    d = cfg.hardware.delay
    return float(np.linalg.eigvalsh(0.5 * (G + G.T)).max()) * (d + 1) ** (d + 1) / d**d


def compile_config(cfg: RunConfig) -> Run:
    """The parameter records the compiled loop reads: Run(kind, Model, Bounds, Diff, Tsm, Zerg, Osc, JtPd, Sim)."""
    ctl = cfg.controller
    noisy = not isinstance(cfg.uncertainty.noise, NoNoise)
    d = ctl.differentiator
    estimated = d.positions == "estimated" or (d.positions == "auto" and noisy)
    enabled = ctl.velocities == "differentiator"
    diff = Diff(
        enabled=enabled, use_estimates=bool(estimated and enabled),
        l0q=float(d.lambda0_q), l1q=float(d.lambda1_q), l0e=float(d.lambda0_e), l1e=float(d.lambda1_e),
        zero_init=d.init == "zero", scheme=DISCRETIZATIONS[d.discretization],
    )
    model = model_params(cfg)
    if isinstance(ctl, TSMController):
        kind = TSM
        tsm = Tsm(
            with_objective=bool(ctl.objective), boundary_layer=ctl.switching == "boundary_layer",
            epsilon=float(ctl.epsilon), true_norms=ctl.norms == "true_norms",
            implicit=ctl.switching == "implicit",
            hb=float(cfg.simulation.control_period) * nominal_input_gain(cfg) if ctl.switching == "implicit" else 0.0,
            c=float(ctl.c), c_prime=float(ctl.c_prime), lambda0=float(ctl.lambda_0), lambda1=float(ctl.lambda_1),
            alpha1=float(ctl.alpha1), alpha2=float(ctl.alpha2),
        )
        zerg = _ZERG_UNUSED
    elif isinstance(ctl, ZergerogluController):
        kind = ZERGEROGLU
        tsm = _TSM_UNUSED
        Y_hat = cfg.uncertainty.Y_hat
        if Y_hat is None:
            Y_hat = (*model.Y, model.d[0], model.d[1])
        zerg = Zerg(
            K=float(ctl.K), alpha=float(ctl.alpha), k_null=float(ctl.k_null), Delta=float(ctl.Delta),
            eps_R=float(ctl.epsilon_R),
            r_sign=1.0 if ctl.r_sign == "desired_minus_actual" else -1.0,
            null_sign=-1.0 if ctl.null_space_sign == "descend" else 1.0,
            implicit=ctl.robust_term == "implicit",
            hb=float(cfg.simulation.control_period * cfg.uncertainty.bounds.Lambda_max),
            Y_hat=vec(Y_hat),
            X_model=model.X if ctl.kinematics == "exact" else model.X_hat,
        )
    else:
        kind, tsm, zerg = (OSC if isinstance(ctl, OSCController) else JT_PD), _TSM_UNUSED, _ZERG_UNUSED
    osc, jtpd = _task_space_records(cfg, model)
    s = cfg.simulation
    hw = cfg.hardware
    hardware = Hardware(
        q_res=float(hw.encoder_resolution or 0.0), p_res=float(hw.task_sensor_resolution or 0.0),
        limited=hw.torque_limit is not None, limit=vec(hw.torque_limit or (0.0, 0.0, 0.0)), delay=int(hw.delay),
    )
    sim = Sim(n_steps=int(s.n_steps), substeps=int(s.substeps), h=float(s.dt), record_every=int(s.record_every),
              max_speed=float(s.max_joint_speed), noise=noisy, hardware=hardware)
    return Run(kind, model, bounds_params(cfg), diff, tsm, zerg, osc, jtpd, sim)


def _task_space_records(cfg: RunConfig, model: Model) -> tuple[Osc, JtPd]:
    """The Osc and JtPd records: the run's own from its gains, the other one unused (same types)."""
    ctl = cfg.controller
    Y_hat = model.Y if cfg.uncertainty.Y_hat is None else vec(cfg.uncertainty.Y_hat[:9])
    osc, jtpd = _OSC_UNUSED, _JTPD_UNUSED
    if isinstance(ctl, OSCController | JtPdController):
        mu2 = float(ctl.mu) ** 2 if ctl.pseudo_inverse == "damped" else 0.0
        if isinstance(ctl, OSCController):
            osc = Osc(Kp=float(ctl.K_p), Kd=float(ctl.K_d), Kdn=float(ctl.K_dn), kA=float(ctl.k_A),
                      torque_null=ctl.null_space == "torque", mu2=mu2, Y_hat=Y_hat)
        else:
            jtpd = JtPd(Kp=float(ctl.K_p), Kv=float(ctl.K_v), Kq=float(ctl.K_q), k_null=float(ctl.k_N), mu2=mu2,
                        Y_hat=Y_hat)
    return osc, jtpd


# The record of the controller a run does not use: the same types, so one compiled loop serves all.
_TSM_UNUSED = Tsm(True, False, 1.0, False, False, 1.0, 1.0, 1.0, 1.0, 1.0, 0.6, 0.75)
_ZERG_UNUSED = Zerg(1.0, 1.0, 0.0, 1.0, 1.0, 1.0, -1.0, False, 1.0, (0.0,) * 11, (1.0,) * 3)
_OSC_UNUSED = Osc(1.0, 1.0, 0.0, 0.0, False, 0.0, (0.0,) * 9)
_JTPD_UNUSED = JtPd(1.0, 1.0, 0.0, 0.0, 0.0, (0.0,) * 9)


def task_dims(cfg: RunConfig) -> tuple[int, int]:
    """(columns of e_hat, columns of s) recorded for this controller."""
    ctl = cfg.controller
    if isinstance(ctl, TSMController):
        nt = 3 if ctl.objective else 2
        return nt, nt
    return (2, 3) if isinstance(ctl, ZergerogluController) else (2, 2)  # osc, jt_pd: (e, e-dot) they used
