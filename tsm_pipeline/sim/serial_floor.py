"""The A-optimal perfect tracker of a serial chain (the generic core): ``sim.floor`` over n joints.

Along t, solve the extended inverse kinematics f(q*) = (p_d^e(t), 0) of ``model.extended`` (e = 0 and
e^a = 0: the r components of the objective's gradient in the null space vanish), then, Eq. (2.1),

    qd*  = J^-1 (pd_dot, 0),   qdd* = J^-1 ((pd_ddot, 0) - Jdot qd*),
    tau* = M qdd* + C qd* + G + D(q*, qd*)

with the true chain and its friction (2.3) per joint, for a position task: the planar (x, y), m = 2 (the paper's
arm, a planar arm), or the spatial (x, y, z), m = 3 (a URDF arm), whose r = n - 3 > 1 components take the run's
reduced-gradient basis Z (``compile.run_objective``: its basic joints at q(0)). For n = 3 with the paper arm's
physical parameters this is ``sim.floor``'s closed form (tests/test_serial_floor.py). Its metrics are the
``metrics.floor_*`` of every run of a position task.
"""

from __future__ import annotations

import numpy as np

from ..config.schemas import RunConfig, as_config
from ..model import serial as se
from ..model.chain import Chain
from ..model.extended import PLANAR_POSITION, SPATIAL_POSITION, TaskObjective, extended_task
from ..model.trajectories import desired_pose
from ..paper import TORQUE_WINDOW
from .arm_chain import true_chain
from .compile import run_objective, task_space, task_trajectory
from .floor import TorqueFloor


def _extended(chain: Chain, obj: TaskObjective, q: np.ndarray, qd: np.ndarray | None = None):
    """``model.extended.extended_task`` of the run's objective (its task space and basic joints)."""
    return extended_task(chain, q, obj.q_rest, obj.cK, obj.normalized, qd, obj.space, obj.basic)


def _newton(chain: Chain, obj: TaskObjective, q: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, bool, float]:
    """Solve f(q) = target, Eq. (2.10), by damped Newton steps (at most 0.2 rad per iteration), as ``sim.floor``."""
    residual = np.inf
    for _ in range(50):
        task = _extended(chain, obj, q)
        r = task.f - target
        residual = float(np.linalg.norm(r))
        if residual < 1e-12:
            return q, True, residual
        dq = np.linalg.solve(task.J, r)
        q = q - min(1.0, 0.2 / max(float(np.linalg.norm(dq)), 1e-300)) * dq
    return q, False, residual


def has_floor(cfg: RunConfig) -> bool:
    """Whether the run has an A-optimal perfect tracker here: a position task, planar or spatial; the pose tasks
    have none yet."""
    return task_space(cfg) in (PLANAR_POSITION, SPATIAL_POSITION)


def serial_torque_floor(config: RunConfig | dict) -> TorqueFloor:
    """The A-optimal perfect tracker's torque tau*(t) of a run on the generic core, on its recording grid."""
    cfg = as_config(config)
    if not has_floor(cfg):
        raise ValueError("the A-optimal perfect tracker covers the position tasks (x, y) and (x, y, z) only: this "
                         f"run's task is {cfg.task.kind!r} on a {cfg.robot.kind!r} arm")
    sim = cfg.simulation
    chain, d = true_chain(cfg)
    n = chain.n
    obj = run_objective(cfg, chain)
    m = obj.m
    kind, params = task_trajectory(cfg, chain)
    t = np.arange(sim.n_steps // sim.record_every + 1) * sim.record_period
    out = {k: np.empty((t.size, n)) for k in ("q", "qd", "qdd", "tau")}
    q_init = np.array(cfg.robot.q_init, float)
    q, qd = q_init.copy(), np.zeros(n)
    target = np.zeros(n)
    for i, ti in enumerate(t):
        des = desired_pose(kind, params, float(ti))
        target[:m] = des["p"][:m]
        # predictor: continue along the previous velocity, then correct on the manifold
        q, converged, residual = _newton(chain, obj, q + sim.record_period * qd, target)
        if not converged:
            raise RuntimeError(f"extended inverse kinematics did not converge at t = {ti:.6g} s "
                               f"(residual {residual:.3e})")
        J = _extended(chain, obj, q).J
        qd = np.linalg.solve(J, np.concatenate([des["v"][:m], np.zeros(n - m)]))
        Jdot_qd = _extended(chain, obj, q, qd).ad
        qdd = np.linalg.solve(J, np.concatenate([des["a"][:m], np.zeros(n - m)]) - Jdot_qd)
        tau = se.inverse_dynamics(chain, q, qd, qdd) + se.friction_torque(q, qd, d, q_init)
        out["q"][i], out["qd"][i], out["qdd"][i], out["tau"][i] = q, qd, qdd, tau
    return TorqueFloor(t=t, **out)


def serial_floor_metrics(config: RunConfig | dict, window=TORQUE_WINDOW) -> dict[str, float]:
    """``sim.floor.floor_metrics`` of a run on the generic core: both torque-norm readings of tau* over
    ``window`` and the peak of ||tau*||."""
    fl = serial_torque_floor(config)
    l1, l2 = fl.norms(window)
    return {"floor_torque_norm_integral": l1, "floor_torque_norm_l2": l2,
            "floor_peak_torque": float(np.linalg.norm(fl.tau, axis=1).max())}
