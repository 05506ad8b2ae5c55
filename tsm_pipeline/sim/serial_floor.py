"""The A-optimal perfect tracker of a serial chain (the generic core): ``sim.floor`` over n joints.

Along t, solve the extended inverse kinematics f(q*) = (p_d^e(t), 0) of ``model.extended`` (e = 0 and
e^a = 0: the r components of the objective's gradient in the null space vanish), then, Eq. (2.1),

    qd*  = J^-1 (pd_dot, 0),   qdd* = J^-1 ((pd_ddot, 0) - Jdot qd*),
    tau* = M qdd* + C qd* + G + D(q*, qd*)

with the true chain and its friction (2.3) per joint. For n = 3 with the paper arm's physical parameters this
is ``sim.floor``'s closed form (tests/test_serial_floor.py). Its metrics are the ``metrics.floor_*`` of every
run; the least-torque floors (``sim.least_torque``) are the paper's arm's only.
"""

from __future__ import annotations

import numpy as np

from ..config.schemas import RunConfig, as_config
from ..model import serial as se
from ..model.chain import Chain
from ..model.extended import PLANAR_POSITION, extended_task, task_objective
from ..model.trajectories import desired_motion
from ..paper import TORQUE_WINDOW
from .arm_chain import true_chain
from .compile import q_rest, task_space, trajectory_params
from .floor import TorqueFloor


def _newton(chain: Chain, obj, q: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, bool, float]:
    """Solve f(q) = target, Eq. (2.10), by damped Newton steps (at most 0.2 rad per iteration), as ``sim.floor``."""
    residual = np.inf
    for _ in range(50):
        task = extended_task(chain, q, obj.q_rest, obj.cK, obj.normalized)
        r = task.f - target
        residual = float(np.linalg.norm(r))
        if residual < 1e-12:
            return q, True, residual
        dq = np.linalg.solve(task.J, r)
        q = q - min(1.0, 0.2 / max(float(np.linalg.norm(dq)), 1e-300)) * dq
    return q, False, residual


def has_floor(cfg: RunConfig) -> bool:
    """Whether the run has an A-optimal perfect tracker here: the planar position task (the paper's arm, a planar
    arm); the spatial and pose tasks have none yet."""
    return task_space(cfg) == PLANAR_POSITION


def serial_torque_floor(config: RunConfig | dict) -> TorqueFloor:
    """The A-optimal perfect tracker's torque tau*(t) of a run on the generic core, on its recording grid."""
    cfg = as_config(config)
    if not has_floor(cfg):
        raise ValueError("the A-optimal perfect tracker covers the planar position task (x, y) only: this run's "
                         f"task is {cfg.task.kind!r} on a {cfg.robot.kind!r} arm")
    sim = cfg.simulation
    chain, d = true_chain(cfg)
    n = chain.n
    obj = task_objective(q_rest(cfg), cfg.objective.c_A * np.array(cfg.objective.K_A, float),
                         cfg.objective.null_space == "normalized")
    kind, params = trajectory_params(cfg)
    params = tuple(float(x) for x in params)
    t = np.arange(sim.n_steps // sim.record_every + 1) * sim.record_period
    out = {k: np.empty((t.size, n)) for k in ("q", "qd", "qdd", "tau")}
    q_init = np.array(cfg.robot.q_init, float)
    q, qd = q_init.copy(), np.zeros(n)
    target = np.zeros(n)
    for i, ti in enumerate(t):
        p, pd, pdd = desired_motion(kind, params, float(ti))
        target[:2] = p[0], p[1]
        # predictor: continue along the previous velocity, then correct on the manifold
        q, converged, residual = _newton(chain, obj, q + sim.record_period * qd, target)
        if not converged:
            raise RuntimeError(f"extended inverse kinematics did not converge at t = {ti:.6g} s "
                               f"(residual {residual:.3e})")
        J = extended_task(chain, q, obj.q_rest, obj.cK, obj.normalized).J
        qd = np.linalg.solve(J, np.concatenate([(pd[0], pd[1]), np.zeros(n - 2)]))
        Jdot_qd = extended_task(chain, q, obj.q_rest, obj.cK, obj.normalized, qd=qd).ad
        qdd = np.linalg.solve(J, np.concatenate([(pdd[0], pdd[1]), np.zeros(n - 2)]) - Jdot_qd)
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
