"""The A-optimal perfect tracker: the torque of the motion with e = 0 and e^a = 0 (docs/interpretation.md).

Along t, solve the extended inverse kinematics f(q*, X) = (p_d^e(t), 0) (the A-optimal posture on
the self-motion manifold, e = 0), then

    qd*  = J^-1 (pd_dot, 0),   qdd* = J^-1 ((pd_ddot, 0) - Jdot qd*),
    tau* = M qdd* + C qd* + G + D(q*, qd*)                                   (2.1)

with the true model and friction. tau* is what any controller must deliver to track p_d exactly
with e^a = 0; it is not a lower bound over all joint motions that track p_d: another self-motion can
need less (``least_torque``, the least-torque perfect tracker). Its names (``torque_floor``,
``metrics.floor_*``) predate that finding and stay, so that stored indexes and callers read as before.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..config.schemas import RunConfig, as_config
from ..model.dynamics import torque
from ..model.jit import entry, kernel
from ..model.kinematics import extended_jacobian_dq_into, extended_kinematics, link_trig, tail_sums
from ..model.trajectories import desired_motion
from ..model.vec3 import ZERO3, axpy3, norm3
from ..paper import TORQUE_WINDOW
from . import metrics as mx
from .compile import model_params
from .contract import FLOOR_TORQUE, frame


@dataclass(frozen=True)
class TorqueFloor:
    """The A-optimal perfect tracker's motion and torque on the recording grid: t (N,), q, qd, qdd, tau (N, 3)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray

    def to_frame(self) -> pd.DataFrame:
        """tau* as a DataFrame indexed by t [s], columns tau1..tau3 (``FLOOR_TORQUE``)."""
        return frame(self.t, {"tau": self.tau}, {"tau": FLOOR_TORQUE.columns})

    def norms(self, window=TORQUE_WINDOW) -> tuple[float, float]:
        """Both torque-norm readings of tau* over ``window``, as ``metrics.torque_norms``."""
        nv = np.linalg.norm(self.tau, axis=1)
        dt = np.diff(self.t)
        inc = np.concatenate([[0.0], 0.5 * (nv[1:] + nv[:-1]) * dt])
        inc2 = np.concatenate([[0.0], 0.5 * (nv[1:] ** 2 + nv[:-1] ** 2) * dt])
        return mx.torque_norms(self.t, np.column_stack([np.cumsum(inc), np.cumsum(inc2)]), window)


@kernel
def _solve3(J, b):
    """x = J^-1 b for a 3x3 J (a tuple of rows), by Cramer's rule."""
    (a, b_, c), (d, e, f), (g, h, i) = J
    A, B, C = e * i - f * h, f * g - d * i, d * h - e * g  # cofactors of the first row
    inv = 1.0 / (a * A + b_ * B + c * C)
    return (
        inv * (A * b[0] + (c * h - b_ * i) * b[1] + (b_ * f - c * e) * b[2]),
        inv * (B * b[0] + (a * i - c * g) * b[1] + (c * d - a * f) * b[2]),
        inv * (C * b[0] + (b_ * g - a * h) * b[1] + (a * e - b_ * d) * b[2]),
    )


@kernel
def _newton(q, target, m):
    """Solve f(q, X) = target, Eq. (2.10), by damped Newton steps. Returns (q, converged, residual)."""
    residual = np.inf
    for _ in range(50):
        f, J = extended_kinematics(link_trig(q), q, m.X, m.objective, True)
        r = (f[0] - target[0], f[1] - target[1], f[2] - target[2])
        residual = norm3(r)
        if residual < 1e-12:
            return q, True, residual
        dq = _solve3(J, r)
        step = min(1.0, 0.2 / max(norm3(dq), 1e-300))  # at most 0.2 rad per iteration
        q = axpy3(q, -step, dq)
    return q, False, residual


@kernel
def _rate(dJ, a, qd):
    """(dJ/dt qd)_a = sum_k (sum_l dJ[a, k, l] qd_l) qd_k."""
    acc = 0.0
    for k in range(3):
        row = 0.0
        for l in range(3):
            row += dJ[a, k, l] * qd[l]
        acc += row * qd[k]
    return acc


@entry
def _floor_motion(m, t, period, q_out, qd_out, qdd_out, tau_out):
    """The A-optimal perfect tracker's motion and torque at the times t (module docstring), into the arrays.

    Returns (-1, 0.0), or (the sample where the inverse kinematics failed, its residual).
    """
    dJ = np.empty((3, 3, 3))
    q, qd_prev = m.q_init, ZERO3
    for i in range(t.shape[0]):
        p, pd, pdd = desired_motion(m.traj_kind, m.traj_params, t[i])
        # predictor: continue along the previous velocity, then correct on the manifold
        q, converged, residual = _newton(axpy3(q, period, qd_prev), (p[0], p[1], 0.0), m)
        if not converged:
            return i, residual
        trig = link_trig(q)
        _, J = extended_kinematics(trig, q, m.X, m.objective, True)
        qd = _solve3(J, (pd[0], pd[1], 0.0))
        extended_jacobian_dq_into(tail_sums(trig, m.X), q, m.objective, True, dJ)
        Jdqd = (_rate(dJ, 0, qd), _rate(dJ, 1, qd), _rate(dJ, 2, qd))
        qdd = _solve3(J, (pdd[0] - Jdqd[0], pdd[1] - Jdqd[1], -Jdqd[2]))
        tau = torque(q, qd, qdd, m.Y, m.d, m.q_init)
        for a in range(3):
            q_out[i, a], qd_out[i, a], qdd_out[i, a], tau_out[i, a] = q[a], qd[a], qdd[a], tau[a]
        qd_prev = qd
    return -1, 0.0


def torque_floor(config: RunConfig | dict) -> TorqueFloor:
    """The A-optimal perfect tracker's torque tau*(t) of the run's robot and trajectory on its recording grid."""
    cfg = as_config(config)
    sim = cfg.simulation
    t = np.arange(sim.n_steps // sim.record_every + 1) * sim.record_period
    out = {k: np.empty((t.size, 3)) for k in ("q", "qd", "qdd", "tau")}
    failed, residual = _floor_motion(model_params(cfg), t, float(sim.record_period), *out.values())
    if failed >= 0:
        raise RuntimeError(f"extended inverse kinematics did not converge at t = {t[failed]:.6g} s "
                           f"(residual {residual:.3e})")
    return TorqueFloor(t=t, **out)


def floor_metrics(config: RunConfig | dict, window=TORQUE_WINDOW) -> dict[str, float]:
    """``contract.FLOOR_METRICS`` of a run: both torque-norm readings of the A-optimal tracker's tau* over ``window``,
    the peak of ||tau*||."""
    fl = torque_floor(config)
    l1, l2 = fl.norms(window)
    return {"floor_torque_norm_integral": l1, "floor_torque_norm_l2": l2,
            "floor_peak_torque": float(np.linalg.norm(fl.tau, axis=1).max())}
