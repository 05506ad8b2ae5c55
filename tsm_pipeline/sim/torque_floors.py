"""The least-torque floors of a run's arm and path: ``least_torque`` under four nested constraint sets.

For the paper's planar 3R (``arm.PaperArm``) on the run's torque window (``evaluation.torque_window``):

    (a) kinematics   f_e(q(t), X) = p_d(t) only
    (b) elbow        and the elbow branch of q(0): sign(q2(0)) q2(t) >= ELBOW_MARGIN
    (c) range        and every joint within +-JOINT_LIMIT
    (d) speed        and every joint speed within +-SPEED_LIMIT

Each set adds a constraint to the one before, so the sets shrink and the floors rise from (a) to (d); a motion
that respects a set is bounded by its floor and by those of the sets before it. The problem is not convex:
``floors`` starts the optimiser from several motions (``starts``) on a coarse knot grid, keeps the best, and
refines it (``least_torque.refine``). The numbers are the least torque found, not a proof that none is lower
(docs/interpretation.md, "Torque floors").
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..config.identity import keyed_dump
from ..config.schemas import RunConfig, as_config
from .least_torque import READINGS, Constraints, Motion, Tracker, fit_motion, refine, uniform_knots

# The arm, the path and the A-optimal tracker import the compiled model: they are imported where they are used,
# so that the report reads the constraint sets and the stored study without numba.

ELBOW_MARGIN = 0.1  # [rad]: sin q2 >= 0.1, the 2R sub-arm's manipulability X1 X2 |sin q2| at least a tenth of its best
JOINT_LIMIT = math.radians(150.0)  # [rad]: +-150 deg, a common range of revolute joints (no link folds onto another)
SPEED_LIMIT = math.pi  # [rad/s]: 180 deg/s, the rated joint speed of common arms of this size
LEVELS = (16, 32, 64, 128, 256)  # knot intervals on the window of the convergence study
DEGREE = 5  # quintic B-splines: qdd, and so the torque, is C^3


@dataclass(frozen=True)
class ConstraintSet:
    """One of the nested constraint sets: its key, its label in the report, what it adds."""

    key: str
    label: str
    adds: str


CONSTRAINT_SETS = (
    ConstraintSet("kinematics", "(a) kinematics only", "f_e(q, X) = p_d"),
    ConstraintSet("elbow", "(b) elbow branch of q(0)", f"sign(q2(0)) q2 >= {ELBOW_MARGIN:g} rad"),
    ConstraintSet("range", "(c) joint range", f"|q_i| <= {math.degrees(JOINT_LIMIT):.0f} deg"),
    ConstraintSet("speed", "(d) joint-speed limit", f"|qd_i| <= {SPEED_LIMIT:.4g} rad/s (180 deg/s)"),
)
SET_KEYS = tuple(c.key for c in CONSTRAINT_SETS)


def elbow_sign(cfg: RunConfig) -> float:
    """The elbow branch of q(0): the sign of q2(0) (+1 at the stretched elbow q2(0) = 0)."""
    return -1.0 if cfg.robot.q0[1] < 0 else 1.0


def constraints(config: RunConfig | dict, key: str) -> Constraints:
    """The ``Constraints`` of the set ``key`` (module docstring), with the sets before it."""
    cfg = as_config(config)
    if key not in SET_KEYS:
        raise ValueError(f"constraint set must be one of {SET_KEYS}, got {key!r}")
    level = SET_KEYS.index(key)
    lo, hi = np.full(3, -np.inf), np.full(3, np.inf)
    if level >= 1:
        if elbow_sign(cfg) > 0:
            lo[1] = ELBOW_MARGIN
        else:
            hi[1] = -ELBOW_MARGIN
    if level >= 2:
        lo, hi = np.maximum(lo, -JOINT_LIMIT), np.minimum(hi, JOINT_LIMIT)
    qd_max = np.full(3, SPEED_LIMIT) if level >= 3 else None
    return Constraints(key, lo if level else None, hi if level else None, qd_max)


def paper_target(config: RunConfig | dict) -> Callable[[np.ndarray], np.ndarray]:
    """p_d(t) of the run's trajectory at many t, (K, 2) [m]."""
    from ..model.trajectories import desired
    from .compile import trajectory_params

    kind, params = trajectory_params(as_config(config))

    def target(t: np.ndarray) -> np.ndarray:
        return np.array([desired(kind, params, ti)[0] for ti in np.atleast_1d(np.asarray(t, float))])

    return target


def starts(config: RunConfig | dict, window: tuple[float, float], dt: float = 0.01) -> dict[str, np.ndarray]:
    """Initial motions on a grid of step ``dt`` over ``window``: the A-optimal tracker, its mirror on the other
    elbow branch, and the motions that hold the last link at phi = k pi/4 on either branch where reachable."""
    from .arm import PaperArm
    from .floor import torque_floor

    cfg = as_config(config)
    arm = PaperArm.from_config(cfg)
    fl = torque_floor(cfg)
    t = np.linspace(window[0], window[1], int(round((window[1] - window[0]) / dt)) + 1)
    qa = np.column_stack([np.interp(t, fl.t, fl.q[:, i]) for i in range(3)])
    out = {"A-optimal": qa, "A-optimal, other elbow": arm.mirror_elbow(qa)}
    p = paper_target(cfg)(t)
    for k in range(-4, 4):
        for elbow in (1.0, -1.0):
            q = arm.fixed_last_link(p, k * math.pi / 4, elbow)
            if q is not None:
                out[f"phi = {k}pi/4, q2 {'>' if elbow > 0 else '<'} 0"] = q
    return out


@dataclass(frozen=True)
class Floor:
    """The least-torque floor of one constraint set and reading: the refinement levels and where they began."""

    key: str  # constraint set
    reading: str
    start: str  # the initial motion of the best coarse optimum
    levels: tuple[Tracker, ...]  # one per number of intervals, the last the finest
    cpu_seconds: float = math.nan  # the CPU time of the whole search (every start and level)

    @property
    def best(self) -> Tracker:
        return self.levels[-1]


def _admissible(q: np.ndarray, t: np.ndarray, cons: Constraints) -> bool:
    """Whether a start sampled at t respects the speed limits with 5 % to spare (the bounds on q are clipped)."""
    if cons.qd_max is None:
        return True
    return bool(np.all(np.abs(np.gradient(q, t, axis=0)) < 0.95 * np.asarray(cons.qd_max)))


def floors(config: RunConfig | dict, levels: Sequence[int] = LEVELS, keys: Sequence[str] = SET_KEYS,
           readings: Sequence[str] = READINGS, keep: int = 2,
           log: Callable[[str], None] | None = None) -> list[Floor]:
    """The least-torque floor of every constraint set and reading of the run's arm and path.

    Every admissible start (``starts``) is optimised on ``levels[0]`` intervals; the ``keep`` best go on to
    ``levels[1]``, the best of those through the remaining levels. The integral reading starts, besides,
    from the L2 reading's coarse optima. ``log`` receives a line per finished floor.
    """
    from .arm import PaperArm

    cfg = as_config(config)
    window = tuple(cfg.evaluation.torque_window)
    arm, target = PaperArm.from_config(cfg), paper_target(cfg)
    t = np.linspace(window[0], window[1], int(round((window[1] - window[0]) / 0.01)) + 1)
    initial = {name: fit_motion(t, q, window, levels[0], DEGREE) for name, q in starts(cfg, window).items()}
    out = []
    for key in keys:
        cons = constraints(cfg, key)
        coarse_l2: dict[str, Motion] = {}
        for reading in readings:
            clock = time.process_time()
            pool = {name: m for name, m in initial.items() if _admissible(m(t), t, cons)}
            if reading != "l2":
                pool.update({f"{name} (L2 optimum)": m for name, m in coarse_l2.items()})
            tried: list[tuple[float, str, list[Tracker]]] = []
            for name, m in pool.items():
                try:
                    tr = refine(arm, target, m, cons, reading, levels[:1])
                except ValueError:  # the start cannot be brought inside the set
                    continue
                tried.append((tr[-1].value, name, tr))
            tried.sort(key=lambda item: item[0])
            if reading == "l2":
                coarse_l2 = {name: tr[-1].motion for _, name, tr in tried[:keep]}
            finer = [(name, tr + refine(arm, target, tr[-1].motion, cons, reading, levels[1:2]))
                     for _, name, tr in tried[:keep]]
            name, trs = min(finer, key=lambda item: item[1][-1].value)
            trs = trs + refine(arm, target, trs[-1].motion, cons, reading, levels[2:])
            out.append(Floor(key, reading, name, tuple(trs), time.process_time() - clock))
            if log is not None:
                log(f"{key:10s} {reading:8s} {trs[-1].value:9.4f} from {name!r} "
                    f"({len(tried)} starts; by level: {', '.join(f'{tr.value:.4f}' for tr in trs)})")
    return out


def floors_key(config: RunConfig | dict) -> str:
    """What the least-torque floors depend on: the true robot, friction and q(0), the path, the torque window,
    and the constraint sets' constants (a cache key)."""
    d = keyed_dump(as_config(config))
    return json.dumps([d["robot"], d["uncertainty"]["friction"], d["trajectory"], d["evaluation"]["torque_window"],
                       [ELBOW_MARGIN, JOINT_LIMIT, SPEED_LIMIT, DEGREE]], sort_keys=True)


def floor_record(fl: Floor) -> dict:
    """A ``Floor`` as plain data (JSON): every level's numbers and the shape of the finest motion (its coefficients
    are ``fl.best.motion.coefficients``, kept apart: ``motion_of``)."""
    best = fl.best.motion
    return {"set": fl.key, "reading": fl.reading, "start": fl.start, "cpu_seconds": fl.cpu_seconds,
            "levels": [{"intervals": tr.motion.intervals, "integral": tr.integral, "l2": tr.l2,
                        "smoothed": tr.smoothed, "task_error": tr.task_error, "iterations": tr.iterations}
                       for tr in fl.levels],
            "motion": {"window": list(best.window), "intervals": best.intervals, "degree": best.degree}}


def motion_of(record: dict, coefficients: np.ndarray) -> Motion:
    """The finest motion of a ``floor_record`` from its coefficients (intervals + degree, n)."""
    m = record["motion"]
    return Motion(uniform_knots(tuple(m["window"]), m["intervals"], m["degree"]), np.asarray(coefficients, float),
                  m["degree"])


def record_name(record: dict) -> str:
    """The name of a record's coefficients in the stored study's arrays: ``set/reading``."""
    return f"{record['set']}/{record['reading']}"
