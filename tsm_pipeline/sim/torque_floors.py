"""The least-torque floors of a run's arm and path: ``least_torque`` under four nested constraint sets.

For the paper's planar 3R (``arm.PaperArm``) on the run's torque window (``evaluation.torque_window``):

    (a) kinematics   f_e(q(t), X) = p_d(t) only
    (b) elbow        and the elbow branch of q(0): sign(q2(0)) q2(t) >= ELBOW_MARGIN
    (c) range        and every joint within +-JOINT_LIMIT
    (d) speed        and every joint speed within +-SPEED_LIMIT

Each set adds a constraint to the one before, so the sets shrink and the floors rise from (a) to (d); a motion
that respects a set is bounded by its floor and by those of the sets before it.

Any other arm of the generic core (a planar n-R, a URDF arm: ``arm.ChainArm``, its position task) gets (a), (c)
and (d) (``set_keys``): the elbow branch is the 3R's; the joint range is the URDF's position limits, else
+-JOINT_LIMIT, and the speed limit the URDF's velocity limits, else SPEED_LIMIT. Its start is the run's A-optimal
perfect tracker (``serial_floor``); the 3R's mirror and fixed-last-link motions have no counterpart on it.

The problem is not convex: ``floors`` starts the optimiser from several motions (``starts``) on a coarse knot
grid, keeps the best, and refines it (``least_torque.refine``). The numbers are the least torque found, not a
proof that none is lower (docs/interpretation.md, "Torque floors").
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..config.identity import keyed_dump
from ..config.schemas import PaperArm as PaperArmSpec
from ..config.schemas import RunConfig, UrdfArm, as_config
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
CHAIN_SET_KEYS = ("kinematics", "range", "speed")  # any other arm: the elbow set is the 3R's (module docstring)


def is_paper_arm(cfg: RunConfig) -> bool:
    """Whether the run's arm is the paper's closed-form 3R (``arm.PaperArm``), else a chain (``arm.ChainArm``)."""
    return isinstance(cfg.robot, PaperArmSpec)


def set_keys(config: RunConfig | dict) -> tuple[str, ...]:
    """The constraint sets of the run's arm: all four for the paper's 3R, (a), (c), (d) for any other."""
    return SET_KEYS if is_paper_arm(as_config(config)) else CHAIN_SET_KEYS


def joint_limits(cfg: RunConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lower, upper, speed) of the sets (c) and (d): a URDF arm's position and velocity limits, else +-JOINT_LIMIT
    and SPEED_LIMIT at every joint [rad, rad/s]."""
    if isinstance(cfg.robot, UrdfArm):
        lower, upper = cfg.robot.position_limits
        return np.array(lower, float), np.array(upper, float), np.array(cfg.robot.velocity_limits, float)
    n = len(cfg.robot.q_init)
    return np.full(n, -JOINT_LIMIT), np.full(n, JOINT_LIMIT), np.full(n, SPEED_LIMIT)


def set_label(config: RunConfig | dict, key: str) -> str:
    """What the set ``key`` adds for the run's arm (``ConstraintSet.adds`` of the paper's 3R)."""
    if not isinstance(as_config(config).robot, UrdfArm) or key == "kinematics":
        return next(c.adds for c in CONSTRAINT_SETS if c.key == key)
    return "q_i within the URDF's position limits" if key == "range" else "|qd_i| within the URDF's velocity limits"


def elbow_sign(cfg: RunConfig) -> float:
    """The elbow branch of q(0): the sign of q2(0) (+1 at the stretched elbow q2(0) = 0)."""
    return -1.0 if cfg.robot.q0[1] < 0 else 1.0


def constraints(config: RunConfig | dict, key: str) -> Constraints:
    """The ``Constraints`` of the set ``key`` (module docstring), with the sets before it."""
    cfg = as_config(config)
    keys = set_keys(cfg)
    if key not in keys:
        raise ValueError(f"constraint set must be one of {keys} for this arm, got {key!r}")
    if not is_paper_arm(cfg):
        level = keys.index(key)
        lower, upper, speed = joint_limits(cfg)
        return Constraints(key, lower if level else None, upper if level else None, speed if level >= 2 else None)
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


def path_target(config: RunConfig | dict) -> Callable[[np.ndarray], np.ndarray]:
    """p_d(t) of the run's position task at many t, (K, m) [m]: ``paper_target`` on a planar arm, the 3-D path of
    the generic core (``compile.task_trajectory``) on a spatial one."""
    cfg = as_config(config)
    if not isinstance(cfg.robot, UrdfArm):
        return paper_target(cfg)
    from ..model.trajectories import desired_pose
    from .arm_chain import true_chain
    from .compile import task_trajectory

    kind, params = task_trajectory(cfg, true_chain(cfg)[0])

    def target(t: np.ndarray) -> np.ndarray:
        return np.array([desired_pose(kind, params, ti)["p"] for ti in np.atleast_1d(np.asarray(t, float))])

    return target


def arm_of(config: RunConfig | dict):
    """The run's true arm as a ``SerialArm``: ``PaperArm`` for the paper's 3R, else ``ChainArm``."""
    from .arm import ChainArm, PaperArm

    cfg = as_config(config)
    return PaperArm.from_config(cfg) if is_paper_arm(cfg) else ChainArm.from_config(cfg)


def starts(config: RunConfig | dict, window: tuple[float, float], dt: float = 0.01) -> dict[str, np.ndarray]:
    """Initial motions on a grid of step ``dt`` over ``window``: the A-optimal tracker, and for the paper's 3R its
    mirror on the other elbow branch and the motions that hold the last link at phi = k pi/4 on either branch where
    reachable."""
    from .arm import PaperArm
    from .floor import torque_floor

    cfg = as_config(config)
    if not is_paper_arm(cfg):
        from .serial_floor import serial_torque_floor

        fl = serial_torque_floor(cfg)
        t = np.linspace(window[0], window[1], int(round((window[1] - window[0]) / dt)) + 1)
        return {"A-optimal": np.column_stack([np.interp(t, fl.t, fl.q[:, i]) for i in range(fl.q.shape[1])])}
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


def floors(config: RunConfig | dict, levels: Sequence[int] = LEVELS, keys: Sequence[str] | None = None,
           readings: Sequence[str] = READINGS, keep: int = 2,
           log: Callable[[str], None] | None = None) -> list[Floor]:
    """The least-torque floor of every constraint set (default: ``set_keys``) and reading of the run's arm and path.

    Every admissible start (``starts``) is optimised on ``levels[0]`` intervals; the ``keep`` best go on to
    ``levels[1]``, the best of those through the remaining levels. The integral reading starts, besides,
    from the L2 reading's coarse optima. An arm other than the paper's 3R has one start only (``starts``), so its
    sets are searched from the tightest, and each looser set starts, besides, from the tighter sets' best coarse
    optima, which lie inside it (a single start lands in another local optimum for each set, and a looser floor
    above a tighter one would be a plain miss). Refined apart, the looser set's search can still end above a
    tighter set's floor; that floor's motion lies inside the looser set too, so it is then the looser set's floor
    (its ``start`` says so), and the floors are nested at the finest level. ``log`` receives a line per finished
    floor.
    """
    cfg = as_config(config)
    keys = tuple(set_keys(cfg) if keys is None else keys)
    nested = not is_paper_arm(cfg)  # the 3R's search is the stored study's, set by set from (a)
    window = tuple(cfg.evaluation.torque_window)
    arm, target = arm_of(cfg), path_target(cfg)
    t = np.linspace(window[0], window[1], int(round((window[1] - window[0]) / 0.01)) + 1)
    initial = {name: fit_motion(t, q, window, levels[0], DEGREE) for name, q in starts(cfg, window).items()}
    out = []
    tighter: dict[str, dict[str, Motion]] = {reading: {} for reading in readings}  # coarse optima of tighter sets
    inside: dict[str, Floor] = {}  # per reading, the least floor of the tighter sets (nested only)
    for key in sorted(keys, key=SET_KEYS.index, reverse=True) if nested else keys:
        cons = constraints(cfg, key)
        coarse_l2: dict[str, Motion] = {}
        for reading in readings:
            clock = time.process_time()
            pool = {name: m for name, m in initial.items() if _admissible(m(t), t, cons)}
            pool.update(tighter[reading])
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
            if nested:
                tighter[reading].update({f"{name}, then the ({key}) optimum": tr[-1].motion
                                         for _, name, tr in tried[:1]})
            finer = [(name, tr + refine(arm, target, tr[-1].motion, cons, reading, levels[1:2]))
                     for _, name, tr in tried[:keep]]
            name, trs = min(finer, key=lambda item: item[1][-1].value)
            trs = trs + refine(arm, target, trs[-1].motion, cons, reading, levels[2:])
            fl = Floor(key, reading, name, tuple(trs), time.process_time() - clock)
            if nested and reading in inside and inside[reading].best.value < fl.best.value:
                low = inside[reading]
                fl = Floor(key, reading, f"the ({low.key}) floor, inside this set (this set's search: "
                           f"{fl.best.value:.4f} from {name!r})", low.levels, fl.cpu_seconds)
                name, trs = fl.start, list(fl.levels)
            if nested and (reading not in inside or fl.best.value < inside[reading].best.value):
                inside[reading] = fl
            out.append(fl)
            if log is not None:
                log(f"{key:10s} {reading:8s} {trs[-1].value:9.4f} from {name!r} "
                    f"({len(tried)} starts; by level: {', '.join(f'{tr.value:.4f}' for tr in trs)})")
    return sorted(out, key=lambda fl: keys.index(fl.key)) if nested else out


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
