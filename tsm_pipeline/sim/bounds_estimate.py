"""Theorem 1's bounds estimated numerically for an arm (``uncertainty.bounds: computed``, docs/interpretation.md).

The paper prints a, Lambda_max and c1..c6 for its arm (Section 4); for another arm they are read off its true model
on the generic serial core (``model.serial``, ``model.extended``) over a region of postures:

- the reference motion: q(0), the straight joint-space segment from q(0) to q*(0), then q*(t) on ``n_path`` times
  of [0, t_final], q* the A-optimal exact tracker of the run's task, e(q*, t) = 0 (e^e = 0, e^a = 0; Newton on the
  extended task's error, ``model.extended.task_error``);
- the region: the union of the boxes q_ref +- ``margin`` [rad] per joint around every reference posture, sampled at
  the reference postures and ``samples`` seeded uniform points in each box;
- over every sampled q:
  - Lambda_max >= ||M^-1||_F (2.13), M by CRBA;
  - c1 >= ||C(q, qd) qd|| / ||qd||^2 (2.13): C qd = (qd^T H_i qd)_i is quadratic in qd, its max over unit qd is
    at most sqrt(sum_i ||H_i||_2^2), H_i from RNEA by polarisation (an upper bound at each q, not a sample);
  - c2 >= ||G|| (2.13);
  - (c3, c4), (c5, c6): the upper envelope line over the samples (r, y), r = ||q - q_rest||, y = ||J||_F or
    ||dJ/dq||_F of the true task Jacobian (2.15) (the kinematic rows j of a pose task, which its error's de/dq is
    at e = 0): the slope is the least-squares slope (>= 0), the intercept the
    least that keeps every sample below the line; without the objective (Remark 8) c3 = max ||j||_F, c4 = 0
    (c5, c6 likewise);
  - a <= lambda_min(J_hat M^-1 J_hat^T) (3.3) over q and X_hat in the box (2.6) [X_lower, X_upper]: its corners
    (all up to n = 5, ``max_corners`` seeded ones beyond), X_hat and ``samples`` seeded points of the box;
- alpha_0's terms (2.4) from the true friction (2.3) per joint: ||D|| <= max_i d0_i ||q - q(0)|| + max_i d1_i ||qd||
  + ||d2|| + ||d3|| exp(-min_i d4_i ||qd||^2), so d0_upper = max d0_i, d1_upper = max d1_i, d2_upper = ||d2||,
  d3_upper = ||d3||, d4_lower = min d4_i (an exact bound, no sampling).

Each upper bound is multiplied by ``safety`` (>= 1), a divided by it (``sim.compile.computed_bounds``: for a
run). Deterministic (``seed``). It bounds the samples of the region, not the region itself, and nothing outside
it: a motion that leaves the region (a transient larger than ``margin``, a self-motion that drifts without the
objective) may exceed these bounds.
"""

from __future__ import annotations

import itertools
from dataclasses import asdict, dataclass

import numpy as np

from ..model import serial as se
from ..model.chain import Chain, chain_data
from ..model.extended import (
    PLANAR_POSITION,
    basic_joints,
    extended_into,
    task_data,
    task_error_into,
    task_objective,
)
from ..model.records import Bounds, vec
from ..model.trajectories import N_PARAMS, desired_task
from .arm_chain import hat_chain
from .contract import BOUNDS_METRICS

BOUND_NAMES = tuple(q.name.removeprefix("bounds_") for q in BOUNDS_METRICS)


@dataclass(frozen=True)
class BoundsEstimate:
    """The estimated bounds of Theorem 1 (units as ``config.schemas.ModelBounds``) and the samples they bound."""

    a: float
    Lambda_max: float
    c1: float
    c2: float
    c3: float
    c4: float
    c5: float
    c6: float
    d0_upper: float
    d1_upper: float
    d2_upper: float
    d3_upper: float
    d4_lower: float
    n_postures: int  # sampled postures q
    n_X_hat: int  # sampled X_hat for a

    def record(self) -> Bounds:
        """The Bounds record the compiled law reads."""
        return Bounds(a=self.a, Lambda_max=self.Lambda_max, c1=self.c1, c2=self.c2, c3=self.c3, c4=self.c4,
                      c5=self.c5, c6=self.c6, dbar=vec([self.d0_upper, self.d1_upper, self.d2_upper, self.d3_upper,
                                                        self.d4_lower]))

    def values(self) -> dict[str, float]:
        """name -> value of ``BOUND_NAMES``."""
        d = asdict(self)
        return {k: float(d[k]) for k in BOUND_NAMES}


class TaskAt:
    """The extended task of one chain at q on preallocated buffers (``model.extended.extended_into``)."""

    def __init__(self, chain: Chain, obj, with_objective: bool):
        self.chain, self.obj, self.with_obj = chain, obj, with_objective
        self.data, self.task = chain_data(chain), task_data(chain.n, obj.m)
        self.zero = np.zeros(chain.n)

    def __call__(self, q: np.ndarray, second: bool = False):
        extended_into(self.chain, self.data, self.task, self.obj, q, self.zero, self.with_obj, second)
        return self.task

    def error(self, q: np.ndarray, pt) -> tuple[np.ndarray, np.ndarray]:
        """(e, de/dq) of the extended task at q against the desired ``pt`` (``model.extended.task_error``)."""
        n = self.chain.n
        e, ed, pdd = np.zeros(n), np.zeros(n), np.zeros(n)
        task_error_into(self.chain, self.data, self.task, self.obj, q, self.zero, pt, e, ed, pdd)
        return e, self.task.J


def reference_postures(chain: Chain, obj, q0, trajectory, t_final: float, n_path: int = 60,
                       n_approach: int = 10) -> np.ndarray:
    """(K, n) reference postures: q(0), the segment q(0) -> q*(0), the A-optimal exact tracker q*(t), Eqs (2.8)-(2.10).

    q* solves e(q*, t) = 0 by Newton on the extended task's error (with the objective), warm-started along t from
    q(0), with steps of at most 0.1 rad per joint so that it stays on the branch the closed loop reaches.
    """
    task = TaskAt(chain, obj, True)
    kind, params = trajectory
    params = vec(np.pad(np.asarray(params, float), (0, N_PARAMS - len(params))))
    q = np.array(q0, float)
    path = []
    for t in np.linspace(0.0, t_final, n_path):
        pt = desired_task(int(kind), params, float(t))
        for _ in range(200):
            e, J = task.error(q, pt)
            step = np.linalg.solve(J, e)
            q = q - step * min(1.0, 0.1 / max(np.abs(step).max(), 1e-300))  # damped: stay on q(0)'s branch
            if np.abs(step).max() < 1e-12:
                break
        path.append(q.copy())
    q0 = np.asarray(q0, float)
    approach = [q0 + s * (path[0] - q0) for s in np.linspace(0.0, 1.0, n_approach, endpoint=False)]
    return np.array(approach + path)


def region_samples(q_ref: np.ndarray, margin: float, samples: int, rng: np.random.Generator) -> np.ndarray:
    """(K (1 + samples), n): each reference posture and ``samples`` uniform points of its box q_ref +- margin [rad]."""
    k, n = q_ref.shape
    box = q_ref[:, None, :] + rng.uniform(-margin, margin, (k, samples, n))
    return np.concatenate([q_ref, box.reshape(-1, n)])


def X_hat_samples(X_hat, X_lower, X_upper, samples: int, rng: np.random.Generator, max_corners: int = 32) -> np.ndarray:
    """(S, n) estimated lengths of the box (2.6): X_hat, its corners (all, or ``max_corners`` seeded ones) and
    ``samples`` uniform points."""
    lo, hi = np.asarray(X_lower, float), np.asarray(X_upper, float)
    n = lo.shape[0]
    if 2**n <= max_corners:
        corners = np.array(list(itertools.product((0.0, 1.0), repeat=n)))
    else:
        corners = rng.integers(0, 2, (max_corners, n)).astype(float)
    inside = rng.uniform(0.0, 1.0, (samples, n))
    return np.concatenate([np.asarray(X_hat, float)[None], lo + (hi - lo) * np.concatenate([corners, inside])])


def upper_line(r: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """(c, s): the line c + s r above every sample (r_k, y_k), s the least-squares slope (>= 0), c the least such."""
    s = max(0.0, float(np.polyfit(r, y, 1)[0])) if np.ptp(r) > 0 else 0.0
    return float(np.max(y - s * r)), s


def coriolis_gain(chain: Chain, data, q: np.ndarray) -> float:
    """max over unit qd of ||C(q, qd) qd||, bounded above by sqrt(sum_i ||H_i||_2^2), C qd = (qd^T H_i qd)_i (2.13).

    H_i[k, l] by polarisation of RNEA without gravity: h(e_k + e_l) = H_kk + H_ll + 2 H_kl.
    """
    n = chain.n
    zero, eye = np.zeros(n), np.eye(n)

    def h(u):
        se.rnea_into(chain, data, q, u, zero, 0.0)
        return data.tau.copy()

    diag = [h(eye[k]) for k in range(n)]
    H = np.empty((n, n, n))
    for k in range(n):
        H[:, k, k] = diag[k]
        for l in range(k + 1, n):
            H[:, k, l] = H[:, l, k] = 0.5 * (h(eye[k] + eye[l]) - diag[k] - diag[l])
    return float(np.sqrt(np.sum(np.abs(np.linalg.eigvalsh(H)).max(axis=1) ** 2)))


def estimate_bounds(chain: Chain, *, X_hat, X_lower, X_upper, q0, q_rest, cK, normalized: bool, trajectory,
                    t_final: float, with_objective: bool = True, friction=None, margin: float = 0.2,
                    samples: int = 8, safety: float = 1.1, seed: int = 0,
                    space: int = PLANAR_POSITION) -> BoundsEstimate:
    """The bounds a, Lambda_max, c1..c6 (2.13), (2.15), (3.3) and alpha_0's terms (2.4) of a chain over the region
    of the module docstring, for the task ``space`` of ``model.extended``. ``friction``: the true d0..d4 per joint,
    (5, n) (default none: zero terms)."""
    rng_q, rng_x = np.random.default_rng([seed, 0]), np.random.default_rng([seed, 1])  # streams apart: the X_hat
    # samples do not move with the margin
    obj = task_objective(q_rest, cK, normalized, space, basic_joints(chain, q0, space))
    q_ref = reference_postures(chain, obj, q0, trajectory, t_final)
    qs = region_samples(q_ref, margin, samples, rng_q)
    nt = chain.n if with_objective else obj.m
    data, task = chain_data(chain), TaskAt(chain, obj, with_objective)
    Minv = np.empty((qs.shape[0], chain.n, chain.n))
    nJ, ndJ, c1, nG = (np.empty(qs.shape[0]) for _ in range(4))
    for i, q in enumerate(qs):
        q = np.ascontiguousarray(q)
        se.crba_into(chain, data, q)
        Minv[i] = np.linalg.inv(data.M)
        se.rnea_into(chain, data, q, np.zeros(chain.n), np.zeros(chain.n), 1.0)
        nG[i] = np.linalg.norm(data.tau)
        c1[i] = coriolis_gain(chain, data, q)
        tk = task(q, second=True)
        nJ[i], ndJ[i] = np.linalg.norm(tk.J[:nt]), np.linalg.norm(tk.dJ[:nt])
    if with_objective:
        r = np.linalg.norm(qs - np.asarray(q_rest, float), axis=1)
        (c3, c4), (c5, c6) = upper_line(r, nJ), upper_line(r, ndJ)
    else:
        c3, c4, c5, c6 = float(nJ.max()), 0.0, float(ndJ.max()), 0.0
    lam = np.inf
    Xs = X_hat_samples(X_hat, X_lower, X_upper, samples, rng_x)
    for X in Xs:
        hat = TaskAt(hat_chain(chain, X), obj, with_objective)
        Jh = np.array([hat(np.ascontiguousarray(q)).J[:nt].copy() for q in qs])  # J is one buffer
        A = Jh @ Minv @ np.swapaxes(Jh, 1, 2)
        lam = min(lam, float(np.linalg.eigvalsh(0.5 * (A + np.swapaxes(A, 1, 2)))[:, 0].min()))
    d = np.zeros((5, chain.n)) if friction is None else np.asarray(friction, float).reshape(5, chain.n)
    up = safety
    return BoundsEstimate(
        a=lam / safety, Lambda_max=up * float(np.linalg.norm(Minv, axis=(1, 2)).max()), c1=up * float(c1.max()),
        c2=up * float(nG.max()), c3=up * c3, c4=up * c4, c5=up * c5, c6=up * c6,
        d0_upper=float(d[0].max()), d1_upper=float(d[1].max()), d2_upper=float(np.linalg.norm(d[2])),
        d3_upper=float(np.linalg.norm(d[3])), d4_lower=float(d[4].min()), n_postures=int(qs.shape[0]),
        n_X_hat=int(Xs.shape[0]))
