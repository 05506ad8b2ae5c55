"""The torque floors of the paper's setting (issue 20): the least-torque perfect trackers under the nested
constraint sets of ``sim.torque_floors``, their convergence in the knots, a figure of the optimal motions
against the A-optimal perfect tracker, every stored run's distance to its applicable floor (and the check
that none lies below it), and what the gap means for the paper's claim that the objective A lowers the torque.

Cold cost: the optimisation is not repeated here. ``benchmarks/least_torque_floors.py`` ran it once for the
paper's setting and stored every level's numbers and the finest optimal motions in ``least_torque_paper.json``
beside this module; the report evaluates those motions again with the exact friction (milliseconds), checks
that they track p_d and stay inside their set, and uses the numbers of that evaluation. A setting that is
not the stored one (another robot, friction, q(0), path or torque window) is optimised on a coarser grid
(``FALLBACK_LEVELS``, about 80 s of CPU) only when the report is asked to (``tsm report --compute-floors``),
then cached on disk beside the figures; otherwise the section says that its floors are not computed, and how
to compute them, and Table 1 leaves their columns empty: a report build never starts minutes of optimisation
unasked. The same holds for the arms of the planar-arms study and the Panda (``arm_floors_blocks``: each arm's
sets (a), (c), (d) of ``torque_floors.set_keys``, computed only with ``--compute-floors``).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ..config.schemas import RunConfig
from ..sim import torque_floors as tf
from ..sim.least_torque import evaluate
from .catalog import C323, C325, EW, FLOOR_COLOR, JOINT_COLORS, OKABE_ITO, TOL, TRACK_TOL, TW, label_order
from .data import SeriesNotStored, group
from .doc import Block, Figure, Heading, Para, Table, slug
from .runs import Context

STUDY_FILE = Path(__file__).with_name("least_torque_paper.json")  # every level's numbers
STUDY_MOTIONS = STUDY_FILE.with_suffix(".npz")  # the finest optimal motions: B-spline coefficients by set/reading
FALLBACK_LEVELS = (16, 32, 64)
READING_COLUMNS = {"integral": "metrics.torque_norm_integral", "l2": "metrics.torque_norm_l2"}
READING_NAMES = {"integral": "integral", "l2": "L2"}
A_OPTIMAL = {"integral": "metrics.floor_torque_norm_integral", "l2": "metrics.floor_torque_norm_l2"}
SETS = {c.key: c for c in tf.CONSTRAINT_SETS}
SET_LETTER = {c.key: c.label.split(")")[0] + ")" for c in tf.CONSTRAINT_SETS}
# The index columns the floors depend on (``torque_floors.floors_key``): runs that agree on them share the floors.
SETTING_PREFIXES = ("robot.", "uncertainty.friction.", "trajectory.", "evaluation.torque_window")


@dataclass(frozen=True)
class Floors:
    """The verified least-torque floors of one setting, and the arrays of its figure."""

    key: str
    records: tuple[dict, ...]  # ``torque_floors.floor_record``s, with ``check``: the re-evaluated numbers
    origin: str  # where the motions come from (the stored study, or computed here)
    figure: dict[str, np.ndarray]  # ``draw_motions``' arrays: "<set>/t", "<set>/q", "<set>/tau", "a-optimal/..."

    def record(self, key: str, reading: str) -> dict:
        return next(r for r in self.records if r["set"] == key and r["reading"] == reading)

    def value(self, key: str, reading: str) -> float:
        return float(self.record(key, reading)["check"][reading])


def _verified(cfg: RunConfig, records: list[dict], arrays: dict[str, np.ndarray], origin: str) -> Floors:
    """Every record with ``check``: its finest motion evaluated again (exact sign(qd), 1 ms grid), both readings,
    the largest task error and whether it stays inside its set; and the figure's arrays (the L2 optima and the
    A-optimal tracker on a 5 ms grid). This is where the report evaluates the compiled model's expressions."""
    from ..sim.floor import torque_floor
    from ..sim.serial_floor import serial_torque_floor

    arm, target = tf.arm_of(cfg), tf.path_target(cfg)
    checked, figure = [], {}
    for rec in records:
        motion = tf.motion_of(rec, arrays[tf.record_name(rec)])
        t, _, integral, l2, err = evaluate(arm, motion, target)
        inside = tf.constraints(cfg, rec["set"]).holds(motion(t), motion(t, 1), slack=1e-9)
        checked.append({**rec, "check": {"integral": integral, "l2": l2, "task_error": err, "inside": bool(inside)}})
        if rec["reading"] == "l2":
            t, v, *_ = evaluate(arm, motion, target, dt=0.005)
            figure.update({f"{rec['set']}/t": t, f"{rec['set']}/q": motion(t),
                           f"{rec['set']}/tau": np.linalg.norm(v, axis=1)})
    a = torque_floor(cfg) if tf.is_paper_arm(cfg) else serial_torque_floor(cfg)
    w = tuple(cfg.evaluation.torque_window)
    sel = (a.t >= w[0] - 1e-12) & (a.t <= w[1] + 1e-9)
    figure.update({"a-optimal/t": a.t[sel], "a-optimal/q": a.q[sel],
                   "a-optimal/tau": np.linalg.norm(a.tau[sel], axis=1)})
    return Floors(tf.floors_key(cfg), tuple(checked), origin, figure)


_MEMO: dict[str, Floors] = {}


def setting_floors(cfg: RunConfig, cache_dir: Path | None = None, compute: bool = False) -> Floors | None:
    """The verified floors of the setting of ``cfg``: the stored study if it is this setting, else computed here
    when ``compute`` (or found in the disk cache of an earlier build that computed them), else None.

    Cached in memory and, with ``cache_dir``, on disk, keyed on the setting and the stored study's bytes: a
    rebuild reads the check back instead of importing the compiled model again.
    """
    key = tf.floors_key(cfg)
    if key in _MEMO:
        return _MEMO[key]
    study = stored_study()
    stored = study is not None and study[0]["key"] == key
    digest = hashlib.sha256(key.encode() + (STUDY_FILE.read_bytes() + STUDY_MOTIONS.read_bytes() if stored else b""))
    path = None if cache_dir is None else cache_dir / f"least-torque-{digest.hexdigest()[:20]}.npz"
    fl = _load(path, key)
    if fl is None:
        if stored:
            records, arrays = study[0]["floors"], study[1]
            origin = (f"the stored study (`benchmarks/least_torque_floors.py`, {study[0]['date']}, "
                      f"{study[0]['cpu_seconds'] / 60:.0f} min of CPU)")
        elif not compute:
            return None
        else:
            records, arrays = _computed(cfg)
            cpu = sum(r["cpu_seconds"] for r in records)
            origin = (f"computed for this setting on {FALLBACK_LEVELS[-1]} intervals (not the stored study of the "
                      "paper's setting; coarser: 1-3 % higher, and missing p_d by up to a few mm between its "
                      f"collocation points, {cpu:.0f} s of CPU once, then cached)")
        fl = _verified(cfg, records, arrays, origin)
        _save(path, fl)
    _MEMO[key] = fl
    return fl


def _load(path: Path | None, key: str) -> Floors | None:
    if path is None:
        return None
    with contextlib.suppress(OSError, ValueError, KeyError):
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            if meta["key"] == key:
                return Floors(key, tuple(meta["records"]), meta["origin"],
                              {k: z[k] for k in z.files if k != "meta"})
    return None


def _save(path: Path | None, fl: Floors) -> None:
    if path is None:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, meta=json.dumps({"key": fl.key, "records": list(fl.records), "origin": fl.origin}), **fl.figure)
    os.replace(tmp, path)


@functools.cache
def stored_study() -> tuple[dict, dict[str, np.ndarray]] | None:
    """The stored study of the paper's setting (its numbers, its motions' coefficients), or None."""
    with contextlib.suppress(OSError, ValueError, KeyError):
        with np.load(STUDY_MOTIONS) as z:
            return json.loads(STUDY_FILE.read_text()), {k: z[k] for k in z.files}
    return None


def _computed(cfg: RunConfig) -> tuple[list[dict], dict[str, np.ndarray]]:
    """The floors of a setting that is not the stored one, optimised on ``FALLBACK_LEVELS``."""
    fls = tf.floors(cfg, FALLBACK_LEVELS, keep=1)
    records = [tf.floor_record(fl) for fl in fls]
    return records, {tf.record_name(r): fl.best.motion.coefficients for r, fl in zip(records, fls, strict=True)}


# --- which floor applies to a run ------------------------------------------------------------------


def same_setting(runs: pd.DataFrame, ref: pd.Series) -> pd.Series:
    """Rows of ``runs`` whose robot, friction, q(0), path and torque window are those of ``ref`` (the floors'
    setting), compared on the index columns."""
    cols = [c for c in runs.columns if c.startswith(SETTING_PREFIXES)]
    same = pd.Series(True, index=runs.index)
    for c in cols:
        a, b = runs[c], ref[c]
        same &= (a == b) | (a.isna() & pd.isna(b))
    return same


def applicable_set(ctx: Context, run_id: str, cfg: RunConfig) -> str:
    """The tightest constraint set (``torque_floors.SET_KEYS``, nested) that the run's motion respects over its
    torque window (on the recording grid); (a), which bounds every exact tracker, if its motion is not stored."""
    try:
        ts = ctx.ts(run_id, ("q", "qd"))
    except SeriesNotStored:  # a metrics-only run (recording: series: none)
        return tf.SET_KEYS[0]
    t = ts.index.to_numpy(float)
    w = tuple(cfg.evaluation.torque_window)
    sel = (t >= w[0] - 1e-12) & (t <= w[1] + 1e-9)
    q, qd = group(ts, "q")[sel], group(ts, "qd")[sel]
    keys = tf.set_keys(cfg)
    best = keys[0]
    for key in keys[1:]:
        if not tf.constraints(cfg, key).holds(q, qd):
            break
        best = key
    return best


def distances(ctx: Context, runs: pd.DataFrame, floors: Floors, cfg: RunConfig) -> pd.DataFrame:
    """Per run of the floors' setting that meets the tolerance: its applicable set and both readings over the
    applicable floor (< 1: below it)."""
    rows = []
    for r in runs.to_dict("records"):
        key = applicable_set(ctx, r["run_id"], cfg)
        row = {"study": r["study"], "label": r["label"], "case": r["case"], "run_id": r["run_id"], "set": key}
        for reading, col in READING_COLUMNS.items():
            row[reading] = float(r[col])
            row[f"over_{reading}"] = float(r[col]) / floors.value(key, reading)
        rows.append(row)
    return pd.DataFrame(rows)


def tracking_runs(ctx: Context, ref: pd.Series) -> pd.DataFrame:
    """Complete runs of the floors' setting that meet the tolerance over their error window."""
    runs = ctx.runs.drop_duplicates("run_id")
    ok = (runs["status"] == "ok") & (runs["metrics.max_abs_ee"] <= TRACK_TOL) & same_setting(runs, ref)
    return runs[ok]


# --- the section ---------------------------------------------------------------------------------


def reference_run(ctx: Context) -> pd.Series | None:
    """A run of the paper's setting to take the floors' configuration from (experiment 1 or 2)."""
    for study in ("exp1", "exp2"):
        df = ctx.study(study)
        if len(df):
            return df.iloc[0]
    return None


def floors_section(ctx: Context) -> list[Block]:
    ref = reference_run(ctx)
    if ref is None:
        return [Para("No run of experiment 1 or 2 in the store: the floors of the paper's setting are not shown.")]
    cfg = ctx.source.config(ref["run_id"])
    fl = setting_floors(cfg, ctx.source.cache_dir, ctx.compute_floors)
    if fl is None:
        return [Para("The least-torque floors are stored for the paper's Section 4 setting only (computed once, "
                     "`benchmarks/least_torque_floors.py`); the runs of experiment 1 here have another setting (robot, "
                     "friction, q(0), path or torque window), so its floors are not shown and Table 1 leaves their "
                     "columns empty. `tsm report --compute-floors` optimises them for this setting (about 80 s of "
                     "CPU, then cached beside the figures).")]
    aopt = {reading: float(ref[col]) for reading, col in A_OPTIMAL.items()}
    blocks: list[Block] = [Para(
        f"The A-optimal perfect tracker (Table 1) is the torque of one exact tracker, the one with e^a = 0. A "
        "redundant arm can track p_d with another self-motion. The **least-torque perfect tracker** is the joint "
        f"motion q(t) on the torque window {TW} s with f_e(q(t), X) = p_d(t) exactly that needs the least torque "
        "in each reading, with the true M, C, G and the friction D of (2.3); its state at the window's start is "
        "free. It is found by joint-space collocation (quintic B-splines of q, the task as equality constraints, "
        "a Newton SQP; docs/interpretation.md, \"Torque floors\"), under four nested constraint sets. The motions "
        f"come from {fl.origin}; the numbers below are the exact re-evaluation of those motions.")]
    blocks.append(_floors_table(fl, aopt))
    blocks.append(_convergence_table(fl))
    png = ctx.figure("least_torque_motion", draw_motions, fl.figure, {k: c.label for k, c in SETS.items()})
    blocks.append(Figure([png], "The least-torque perfect trackers of the L2 reading under (a) and (b) and (d): "
                                "joint angles (solid) against the A-optimal perfect tracker's (dashed), and "
                                f"||tau(t)|| of each against the A-optimal tracker's (black dashed) over {TW} s.",
                         key="least_torque_motion"))
    runs = tracking_runs(ctx, ref)
    dist = distances(ctx, runs, fl, cfg) if len(runs) else pd.DataFrame()
    blocks.append(_distance_table(dist))
    blocks.append(Para(_check(dist, fl)))
    blocks.append(Para(_meaning(dist, fl, aopt)))
    return blocks


def _floors_table(fl: Floors, aopt: dict[str, float]) -> Table:
    rows = []
    for c in tf.CONSTRAINT_SETS:
        row = {"constraint set": c.label, "adds": c.adds}
        for reading in ("l2", "integral"):
            rec = fl.record(c.key, reading)
            name = READING_NAMES[reading]
            row[f"floor, {name}"] = fl.value(c.key, reading)
            row[f"A-optimal / floor ({name})"] = aopt[reading] / fl.value(c.key, reading)
            row[f"max |f_e(q) - p_d| ({name}) [m]"] = rec["check"]["task_error"]
        row["inside its set"] = "yes" if all(fl.record(c.key, r)["check"]["inside"] for r in READING_NAMES) else "NO"
        row["intervals"] = fl.record(c.key, "l2")["motion"]["intervals"]
        row["best start (L2)"] = fl.record(c.key, "l2")["start"]
        row["CPU of the search [s]"] = sum(fl.record(c.key, r).get("cpu_seconds", math.nan) for r in READING_NAMES)
        rows.append(row)
    return Table(list(rows[0]), rows, f"The least-torque floors over {TW} s (the tracker's torque, both readings), "
                 f"the A-optimal perfect tracker ({aopt['l2']:.4g} L2, {aopt['integral']:.4g} integral) over each, "
                 "how exactly each optimal motion tracks p_d on a 1 ms grid, and the CPU time of its search "
                 "(every start and refinement level, both readings).", key="least_torque_floors")


def _convergence_table(fl: Floors) -> Table:
    """One row per floor: its value on each number of intervals and the change of the last refinement."""
    levels = sorted({lev["intervals"] for rec in fl.records for lev in rec["levels"]})
    rows = []
    for rec in fl.records:
        values = {lev["intervals"]: lev[rec["reading"]] for lev in rec["levels"]}
        last, before = (rec["levels"][i][rec["reading"]] for i in (-1, -2))
        rows.append({"constraint set": SET_LETTER[rec["set"]], "reading": READING_NAMES[rec["reading"]],
                     **{f"N = {n}": values.get(n, math.nan) for n in levels},
                     "last change": (last - before) / before,
                     "max |f_e(q) - p_d| at the last N [m]": rec["levels"][-1]["task_error"]})
    return Table(list(rows[0]), rows, "Convergence: each floor on N uniform knot intervals, N doubled from level to "
                 "level (the smoothing of sign(qd) and the bounds' inward margin shrink with the knot spacing), each "
                 "level from the previous optimum; the last change is relative.",
                 formats={"last change": _pct}, key="least_torque_convergence")


def _pct(x) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{100 * x:+.3f}%"


def _distance_table(dist: pd.DataFrame) -> Table:
    rows = []
    if len(dist):
        for (study, label), g in dist.groupby(["study", "label"], sort=False):
            rows.append({"study": study, "controller": label, "runs meeting the tolerance": len(g),
                         "applicable sets": ", ".join(SET_LETTER[k] for k in tf.SET_KEYS if k in set(g["set"])),
                         "least L2 / its floor": float(g["over_l2"].min()),
                         "least integral / its floor": float(g["over_integral"].min()),
                         "median L2 / its floor": float(g["over_l2"].median())})
        rows.sort(key=lambda r: (r["study"], label_order(r["controller"]), r["controller"]))
    cols = ["study", "controller", "runs meeting the tolerance", "applicable sets", "least L2 / its floor",
            "least integral / its floor", "median L2 / its floor"]
    return Table(cols, rows, f"Every controller's distance to the least-torque floor: the runs of the paper's setting "
                 f"with max |e^e| <= {TOL} m over their error window ({EW} s by default), each against the floor of "
                 "the tightest constraint set its motion respects over the torque window ((a) if its motion is not "
                 "stored; < 1 would be below it).",
                 key="least_torque_distance")


def _check(dist: pd.DataFrame, fl: Floors) -> str:
    if not len(dist):
        return "**Check.** No stored run of this setting meets the tolerance: none can be checked against the floors."
    below = dist[(dist["over_l2"] < 1.0) | (dist["over_integral"] < 1.0)]
    bad = [r for r in fl.records if not r["check"]["inside"] or r["check"]["task_error"] > TRACK_TOL]
    text = (f"**Check.** {len(dist)} stored runs of this setting meet the tolerance; "
            + ("none lies below the floor of its constraint set in either reading (the closest is "
               f"{min(dist['over_l2'].min(), dist['over_integral'].min()):.3f} x its floor)." if not len(below) else
               f"{len(below)} lie below the floor of their constraint set: "
               + ", ".join(f"`{r.run_id}` ({r.study}, {r.label}: {min(r.over_l2, r.over_integral):.3f} x floor "
                           f"{SET_LETTER[r.set]})" for r in below.itertuples())
               + ". **The optimiser has not converged** to the least torque of that set (a local optimum, or too "
                 "few knots): these floors are not lower bounds. (A run that tracks within the tolerance over "
                 f"{EW} s but not over the whole torque window could also lie below; see docs/interpretation.md.)"))
    if bad:
        text += (" **Some optimal motions fail their own check** (they leave their set, or miss p_d by more than "
                 f"the runs' tolerance {TOL} m): "
                 + ", ".join(f"{SET_LETTER[r['set']]} {READING_NAMES[r['reading']]}" for r in bad)
                 + ". Their floors need more knots (`benchmarks/least_torque_floors.py` for the paper's setting).")
    return text


def _meaning(dist: pd.DataFrame, fl: Floors, aopt: dict[str, float]) -> str:
    """What the gap between the A-optimal and the least-torque tracker says about the claim that A lowers the
    torque, with the objective ablation's pair (the boundary-layer law with and without A) if it is stored."""
    b, d = (fl.value(k, "l2") for k in ("elbow", "speed"))
    text = (f"**What the gap means for the paper's claim that A lowers the torque.** On q(0)'s elbow branch the "
            f"A-optimal perfect tracker needs {aopt['l2'] / b:.2f} x the least torque of an exact tracker in the "
            f"L2 reading ({aopt['l2']:.4g} against {b:.4g}), and still {aopt['l2'] / d:.2f} x it within a "
            f"+-150 deg joint range and a {tf.SPEED_LIMIT:.3g} rad/s speed limit ({d:.4g}). The objective A "
            "(2.9) holds the posture near q(0), which the arm in its vertical plane pays for in gravity torque; "
            "the least-torque motions lift and fold the links instead (the figure). So A does not select a "
            "low-torque self-motion: an exact tracker with e^a = 0 needs the A-optimal tracker's torque, and a "
            "controller without e^a = 0 may need less or more depending on where its self-motion drifts (osc "
            "and jt_pd end below the A-optimal tracker at their tuned gains, docs/interpretation.md). What the "
            "paper can claim is relative: A lowers the torque against the same law without A.")
    if len(dist):
        pair = {lab: dist.loc[(dist["study"] == "ablation_objective") & (dist["label"] == lab), "over_l2"]
                for lab in (C323, f"{C325} with (3.23)")}
        if all(len(v) for v in pair.values()):
            w, wo = (float(v.median()) for v in pair.values())
            text += (f" In that sense the stored runs agree: with the boundary layer (3.23) the law with A needs "
                     f"{w:.3f} x the floor of its set and the law without A {wo:.3f} x (objective ablation, "
                     "median over its X_hat errors), a difference of "
                     f"{abs(w - wo) / wo:.1%} against the {1 - 1 / (aopt['l2'] / d):.0%} that the posture could save.")
        text += (f" Every stored run that meets the tolerance needs at least "
                 f"{min(dist['over_l2'].min(), dist['over_integral'].min()):.2f} x the least-torque floor of its "
                 "constraint set.")
    return text


# --- the figure ----------------------------------------------------------------------------------


SET_COLORS = {"kinematics": OKABE_ITO["sky_blue"], "elbow": OKABE_ITO["blue"], "range": OKABE_ITO["bluish_green"],
              "speed": OKABE_ITO["vermillion"]}


def draw_motions(figure: dict[str, np.ndarray], labels: dict[str, str]):
    """2 x 2: q(t) of the least-torque L2 trackers (a), (b), (d) against the A-optimal one, and ||tau(t)||."""
    fig, axes = plt.subplots(2, 2, figsize=(9.6, 6.4), sharex=True)
    ta, qa = figure["a-optimal/t"], figure["a-optimal/q"]
    for ax, key in zip(axes.ravel()[:3], ("kinematics", "elbow", "speed"), strict=True):
        t, q = figure[f"{key}/t"], figure[f"{key}/q"]
        for i in range(q.shape[1]):
            ax.plot(t, q[:, i], color=JOINT_COLORS[i], label=f"$q_{i + 1}$")
            ax.plot(ta, qa[:, i], color=JOINT_COLORS[i], ls="--", lw=0.9)
        ax.set_title(f"least torque (L2), {labels[key]}")
        ax.set_ylabel("q [rad]")
    handles, names = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, names, loc="outside lower center", ncol=3,
               title="solid: the least-torque tracker; dashed: the A-optimal perfect tracker")
    ax = axes[1, 1]
    ax.plot(ta, figure["a-optimal/tau"], color=FLOOR_COLOR, ls="--", lw=1.0, label="A-optimal perfect tracker")
    for key, label in labels.items():
        ax.plot(figure[f"{key}/t"], figure[f"{key}/tau"], color=SET_COLORS[key], lw=1.0, label=label)
    ax.set_title("$\\|\\tau(t)\\|$ of each tracker")
    ax.set_ylabel("$\\|\\tau\\|$ [N m]")
    ax.set_ylim(0, 1.45 * max(float(np.max(figure[k])) for k in figure if k.endswith("/tau")))
    ax.legend(loc="upper left", ncol=2)
    for ax in axes[1]:
        ax.set_xlabel("t [s]")
    return fig


# --- Table 1's columns -----------------------------------------------------------------------------


def table1_distance(ctx: Context, run: pd.Series) -> dict:
    """Table 1's least-torque columns of one run: its applicable set and both readings over that floor."""
    cfg = ctx.source.config(run["run_id"])
    fl = setting_floors(cfg, ctx.source.cache_dir, ctx.compute_floors)
    if fl is None:
        return {}
    key = applicable_set(ctx, run["run_id"], cfg)
    return {"least_set": SET_LETTER[key],
            **{f"over_least_{READING_NAMES[r]}": float(run[col]) / fl.value(key, r)
               for r, col in READING_COLUMNS.items()}}


def least_torque_sentence(ctx: Context, below: list[dict]) -> str:
    """Table 1's integral-reading argument with the least-torque floors: which printed numbers lie below every
    exact tracker (floor (a)) and which only below the A-optimal one."""
    ref = reference_run(ctx)
    if ref is None:
        return ""
    fl = setting_floors(ctx.source.config(ref["run_id"]), ctx.source.cache_dir, ctx.compute_floors)
    if fl is None:
        return ""
    least = fl.value("kinematics", "integral")
    under = [f"{r['controller']} {r['paper']:g}" for r in below if r["paper"] < least]
    over = [f"{r['controller']} {r['paper']:g}" for r in below if r["paper"] >= least]
    text = (f" No exact tracker needs less than the least-torque floor (a), {least:.4g} in that reading "
            f"(section Torque floors)")
    if under:
        text += f": {', '.join(under)} lie below even that, so no exact tracker over {TW} s needs that little"
    if over:
        text += (f"; {', '.join(over)} lies above it, so in that reading it would need a self-motion far from "
                 "the A-optimal one, which (3.12)-(3.13) does not take (e^a -> 0)")
    return text + "."


# --- the floors of another arm (a planar n-R, the Panda) ------------------------------------------


def settings(df: pd.DataFrame) -> list[pd.Series]:
    """One run per arm of a study that is not the paper's closed-form 3R (a planar n-R, a URDF arm) and has a
    position task: the first run of each distinct robot (its first path), whose setting the floors are computed for."""
    robot = [c for c in df.columns if c.startswith("robot.") and not c.startswith("robot.q0")]  # the arm, not q(0)
    out: list[pd.Series] = []
    runs = df.drop_duplicates("run_id")
    chains = runs[runs["robot.kind"].isin(("planar", "urdf"))] if "robot.kind" in runs else runs.iloc[:0]
    if "task.kind" in chains:
        chains = chains[chains["task.kind"].fillna("position") == "position"]
    for _, g in chains.groupby(robot, dropna=False, sort=False):
        out.append(g.iloc[0])
    return out


def arm_floors_blocks(ctx: Context, study: str) -> list[Block]:
    """The least-torque floors of each arm of ``study`` other than the paper's 3R (``settings``), under its
    constraint sets (``torque_floors.set_keys``: (a), (c), (d)), with the A-optimal tracker over each and every
    tracking run of that setting against the floor of the tightest set it respects; computed only with
    ``tsm report --compute-floors`` (then cached), else a sentence that says so."""
    refs = settings(ctx.study(study))
    if not refs:
        return []
    blocks: list[Block] = []
    missing = []
    for ref in refs:
        cfg = ctx.source.config(ref["run_id"])
        fl = setting_floors(cfg, ctx.source.cache_dir, ctx.compute_floors)
        name = _arm_name(cfg)
        if fl is None:
            missing.append(name)
            continue
        blocks.append(_arm_floors_table(ctx, cfg, ref, fl, name))
    if missing:
        blocks.append(Para(f"The least-torque floors of {', '.join(missing)} are not computed here: `tsm report "
                           f"--compute-floors` optimises them (the sets (a), (c), (d) of the section Torque floors, "
                           f"on {FALLBACK_LEVELS[-1]} intervals, then cached beside the figures; measured: 6 min "
                           "of CPU for a planar 4R, 55 min for the Panda)."))
    return blocks


def _arm_name(cfg: RunConfig) -> str:
    robot = cfg.robot
    if robot.kind == "urdf":
        return f"the {getattr(robot, 'model', None) or 'URDF arm'} ({len(robot.q_init)} joints)"
    return f"the planar {len(robot.q_init)}R"


def _arm_floors_table(ctx: Context, cfg: RunConfig, ref: pd.Series, fl: Floors, name: str) -> Table:
    runs = tracking_runs(ctx, ref)
    dist = distances(ctx, runs, fl, cfg) if len(runs) else pd.DataFrame()
    rows = []
    for key in tf.set_keys(cfg):
        row = {"constraint set": SETS[key].label, "adds": tf.set_label(cfg, key)}
        for reading in ("l2", "integral"):
            rname = READING_NAMES[reading]
            row[f"floor, {rname}"] = fl.value(key, reading)
            aopt = float(ref.get(A_OPTIMAL[reading], math.nan))
            row[f"A-optimal / floor ({rname})"] = aopt / fl.value(key, reading)
        row["max |f_e(q) - p_d| [m]"] = max(fl.record(key, r)["check"]["task_error"] for r in READING_NAMES)
        row["inside its set"] = "yes" if all(fl.record(key, r)["check"]["inside"] for r in READING_NAMES) else "NO"
        row["CPU of the search [s]"] = sum(fl.record(key, r).get("cpu_seconds", math.nan) for r in READING_NAMES)
        sel = dist[dist["set"] == key] if len(dist) else dist
        row["tracking runs whose tightest set it is"] = len(sel)
        row["least run / floor (L2)"] = float(sel["over_l2"].min()) if len(sel) else math.nan
        rows.append(row)
    return Table(list(rows[0]), rows, f"The least-torque floors of {name} over {tuple(cfg.evaluation.torque_window)} "
                 f"s ({fl.origin}), both readings, the A-optimal perfect tracker over each, how exactly each optimal "
                 "motion tracks p_d on a 1 ms grid, and the stored runs of this setting that meet the tolerance, each "
                 "against the floor of the tightest set its motion respects (< 1 would be below it).",
                 key=f"least_torque_{slug(name).replace('-', '_')}")


def heading() -> Heading:
    return Heading(2, "Torque floors: the A-optimal and the least-torque perfect trackers", anchor="floors")

