"""Compile a validated ``RunConfig`` into the flat parameter records the compiled loop reads."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..config.identity import keyed_dump
from ..config.schemas import (
    Circle,
    Circle3D,
    ComputedBounds,
    Figure8,
    FrictionBounds,
    Lemniscate,
    ModelBounds,
    NoNoise,
    PaperArm,
    PhysicalDynamics,
    PlanarArm,
    PoseTask,
    RunConfig,
    SetPoint,
)
from ..control.differentiator import DISCRETIZATIONS
from ..controllers.base import Differentiator
from ..controllers.registry import declaration
from ..controllers.tsm import TSMController
from ..model import serial, trajectories
from ..model.chain import Chain
from ..model.dynamics import regressor_from_physical
from ..model.extended import SPACES, TaskObjective, basic_joints, task_objective
from ..model.records import Bounds, Diff, Hardware, Model, Objective, Run, Sim, vec
from .arm_chain import true_chain
from .bounds_estimate import BoundsEstimate, estimate_bounds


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
    return np.array(cfg.objective.q_rest if cfg.objective.q_rest is not None else cfg.robot.q_init, float)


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


def task_space(cfg: RunConfig) -> int:
    """The task space of ``model.extended`` of a run on the generic core: its task on a planar or a spatial arm."""
    planar = isinstance(cfg.robot, PaperArm | PlanarArm)
    kind = "pose" if isinstance(cfg.task, PoseTask) else "position"
    return SPACES[f"{'planar' if planar else 'spatial'}_{kind}"]


def run_objective(cfg: RunConfig, chain: Chain) -> TaskObjective:
    """The extended task's definition of a run on the generic core: its task space, the objective A (2.9) and N's
    choice, and the basic joints of the reduced-gradient basis at q(0) (``model.extended.basic_joints``)."""
    o, space = cfg.objective, task_space(cfg)
    return task_objective(q_rest(cfg), o.c_A * np.array(o.K_A, float), o.null_space == "normalized", space,
                          basic_joints(chain, cfg.robot.q_init, space))


def rotation_matrix(rotation_vector) -> np.ndarray:
    """Rot(k, theta) of the rotation vector theta k [rad] (Rodrigues)."""
    w = np.asarray(rotation_vector, float)
    theta = float(np.linalg.norm(w))
    if theta == 0.0:
        return np.eye(3)
    k = w / theta
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(theta) * K + (1.0 - np.cos(theta)) * K @ K


def task_trajectory(cfg: RunConfig, chain: Chain) -> tuple[int, np.ndarray]:
    """(kind, params) of ``model.trajectories`` for the generic core (``N_PARAMS`` entries): the planar kinds' five
    and a pose task's desired angle (phi: null = the chain's end-effector angle at q(0)) and ``turning``; a 3-D kind's
    plane (centre, its axes u, v from the normal, ``trajectories.plane_basis``), its numbers and R_0 (orientation:
    null = the end effector's at q(0))."""
    tr, q0 = cfg.trajectory, np.asarray(cfg.robot.q_init, float)
    params = np.zeros(trajectories.N_PARAMS)
    if isinstance(tr, Circle | SetPoint | Lemniscate):
        kind, params[:5] = trajectory_params(cfg)
        ee_angle = float(np.arctan2(chain.ee_R[1, 0], chain.ee_R[0, 0]))
        params[5] = float(q0.sum()) + ee_angle if tr.phi is None else tr.phi
        params[6] = float(getattr(tr, "turning", False))
        return kind, params
    u, v = trajectories.plane_basis(tr.normal)
    params[0:3], params[3:6], params[6:9] = tr.center, u, v
    R0 = serial.frames(chain, q0)[2] if tr.orientation is None else rotation_matrix(tr.orientation)
    params[12:21] = np.asarray(R0, float).reshape(9)
    if isinstance(tr, Circle3D):
        params[9:12] = tr.radius, tr.omega, tr.phase
        params[21] = float(tr.turning)
        return trajectories.CIRCLE_3D, params
    assert isinstance(tr, Figure8)
    params[9:12] = tr.a, tr.b, tr.omega
    return trajectories.FIGURE8, params


def model_params(cfg: RunConfig) -> Model:
    kind, tp = trajectory_params(cfg)
    obj = cfg.objective
    return Model(
        X=vec(cfg.robot.X),
        X_hat=vec(cfg.uncertainty.X_hat),
        Y=vec(true_regressor(cfg)),
        d=vec(friction_vector(cfg)),
        q_init=vec(cfg.robot.q_init),
        qd_init=vec(cfg.robot.qd_init),
        objective=Objective(q_rest=vec(q_rest(cfg)), cK=vec(obj.c_A * np.array(obj.K_A, float)),
                            normalized=obj.null_space == "normalized"),
        traj_kind=int(kind),
        traj_params=vec(tp),
    )


def bounds_params(cfg: RunConfig) -> Bounds:
    """The Bounds record of the law: ``uncertainty.bounds`` as given, or computed (``sim.bounds_estimate``)."""
    b = cfg.uncertainty.bounds
    if isinstance(b, ComputedBounds):
        return computed_bounds(cfg).record()
    f = b.friction
    return Bounds(
        a=float(b.a), Lambda_max=float(b.Lambda_max),
        c1=float(b.c1), c2=float(b.c2), c3=float(b.c3), c4=float(b.c4), c5=float(b.c5), c6=float(b.c6),
        dbar=vec([f.d0_upper, f.d1_upper, f.d2_upper, f.d3_upper, f.d4_lower]),
    )


def computed_bounds(cfg: RunConfig) -> BoundsEstimate:
    """``bounds_estimate.estimate_bounds`` of a run with ``uncertainty.bounds: computed`` (its options) on its true
    chain, for its task (j alone when the TSM controller runs without A); cached per process on what it reads."""
    d = keyed_dump(cfg)
    ctl = cfg.controller
    with_obj = not (isinstance(ctl, TSMController) and not ctl.objective)
    key = repr((d["robot"], d["uncertainty"], d["objective"], d["task"], d["trajectory"], cfg.simulation.t_final,
                with_obj))
    if key not in _BOUNDS_CACHE:
        _BOUNDS_CACHE[key] = _estimate(cfg, with_obj)
    return _BOUNDS_CACHE[key]


_BOUNDS_CACHE: dict[str, BoundsEstimate] = {}  # a study's runs of one arm and trajectory share one estimate


def _estimate(cfg: RunConfig, with_obj: bool) -> BoundsEstimate:
    chain, d = true_chain(cfg)
    unc, b, obj = cfg.uncertainty, cfg.uncertainty.bounds, cfg.objective
    est = estimate_bounds(
        chain, X_hat=unc.X_hat, X_lower=unc.X_lower, X_upper=unc.X_upper, q0=cfg.robot.q_init, q_rest=q_rest(cfg),
        cK=obj.c_A * np.array(obj.K_A, float), normalized=obj.null_space == "normalized",
        trajectory=task_trajectory(cfg, chain), t_final=cfg.simulation.t_final, with_objective=with_obj, friction=d,
        margin=b.margin, samples=b.samples, safety=b.safety, seed=b.seed, space=task_space(cfg))
    if b.friction == "computed":
        return est
    f = b.friction
    return replace(est, d0_upper=f.d0_upper, d1_upper=f.d1_upper, d2_upper=f.d2_upper, d3_upper=f.d3_upper,
                   d4_lower=f.d4_lower)


def bounds_as_values(cfg: RunConfig) -> RunConfig:
    """The run with computed bounds replaced by their values (``ModelBounds``), for what reads
    ``uncertainty.bounds`` as values (a controller's record: b_nominal = a, Zergeroglu's h b_R); else itself."""
    if not isinstance(cfg.uncertainty.bounds, ComputedBounds):
        return cfg
    v = computed_bounds(cfg).values()
    friction = FrictionBounds(**{k: v[k] for k in FrictionBounds.model_fields})
    values = ModelBounds(**{k: v[k] for k in ModelBounds.model_fields if k != "friction"}, friction=friction)
    return cfg.model_copy(update={"uncertainty": cfg.uncertainty.model_copy(update={"bounds": values})})


def bounds_metrics(cfg: RunConfig) -> dict[str, float]:
    """``contract.BOUNDS_METRICS`` of a run with computed bounds: the values its law was given."""
    return {f"bounds_{k}": v for k, v in computed_bounds(cfg).values().items()}


def compile_config(cfg: RunConfig) -> Run:
    """The parameter records the compiled loop reads: Run(needs, Model, Bounds, Diff, the controller's record, Sim).

    The controller's record and needs come from its declaration (``controllers.registry``); a controller schema
    without ``velocities`` and ``differentiator`` runs on exact velocities.
    """
    ctl = cfg.controller
    decl = declaration(ctl.kind)
    model = model_params(cfg)
    s = cfg.simulation
    sim = Sim(n_steps=int(s.n_steps), substeps=int(s.substeps), h=float(s.dt), record_every=int(s.record_every),
              max_speed=float(s.max_joint_speed), noise=not isinstance(cfg.uncertainty.noise, NoNoise),
              hardware=hardware_params(cfg))
    return Run(decl.needs(ctl), model, bounds_params(cfg), diff_params(cfg), decl.record(bounds_as_values(cfg), model),
               sim)


def diff_params(cfg: RunConfig) -> Diff:
    """The Diff record of the run's differentiators (3.27)-(3.28): on with ``velocities: differentiator``; the
    controller sees their position estimates with ``positions: estimated``, or ``auto`` under measurement noise."""
    ctl = cfg.controller
    noisy = not isinstance(cfg.uncertainty.noise, NoNoise)
    d = getattr(ctl, "differentiator", None) or Differentiator()
    estimated = d.positions == "estimated" or (d.positions == "auto" and noisy)
    enabled = getattr(ctl, "velocities", "exact") == "differentiator"
    return Diff(
        enabled=enabled, use_estimates=bool(estimated and enabled),
        l0q=float(d.lambda0_q), l1q=float(d.lambda1_q), l0e=float(d.lambda0_e), l1e=float(d.lambda1_e),
        zero_init=d.init == "zero", scheme=DISCRETIZATIONS[d.discretization],
    )


def hardware_params(cfg: RunConfig) -> Hardware:
    """The Hardware record of ``hardware:`` (its ``limit`` one entry per joint, a URDF arm's effort limits for
    ``torque_limit: urdf``; zeros without a limit)."""
    hw = cfg.hardware
    limit = hw.torque_limits(cfg.robot)
    return Hardware(
        q_res=float(hw.encoder_resolution or 0.0), p_res=float(hw.task_sensor_resolution or 0.0),
        limited=limit is not None, limit=vec(limit or (0.0,) * cfg.robot.n), delay=int(hw.delay),
    )


def compiled_law(cfg: RunConfig):
    """The compiled law of the run's controller (its declaration's ``law`` hook), which the loop calls."""
    return declaration(cfg.controller.kind).law()
