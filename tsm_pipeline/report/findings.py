"""Table 1 (torque norms beside the paper's) and the paper's qualitative claims, held or not held."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from ..paper import GAINS
from .catalog import (
    C45,
    C312,
    C323,
    C325,
    C329,
    EW,
    INTERPRETATION,
    PAPER_TORQUE,
    TOL,
    TRACK_TOL,
    TW,
    in_window,
    label_order,
)
from .doc import Block, Bullets, Para, Table, fmt_num
from .floors import least_torque_sentence, table1_distance
from .runs import Context
from .stepsize import CHATTER_FACTOR, floor_tv_rate

READINGS = {"integral": "metrics.torque_norm_integral", "L2": "metrics.torque_norm_l2"}
FLOORS = {"integral": "metrics.floor_torque_norm_integral", "L2": "metrics.floor_torque_norm_l2"}


def _f(x) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def step_series(ctx: Context, label: str, metric: str) -> dict[float, float]:
    """dt -> metric of ``label`` in the step_size study (complete runs only; NaN for diverged ones)."""
    df = ctx.study("step_size")
    cols = list(dict.fromkeys(["simulation.dt", "status", metric]))  # only these: the index is hundreds wide
    rows = df.loc[df["label"] == label, cols].sort_values("simulation.dt", kind="stable")
    return {float(r["simulation.dt"]): _f(r[metric]) if r["status"] == "ok" else math.nan
            for r in rows.to_dict("records")}


def _steps_of(ctx: Context, *labels: str) -> list[float]:
    """Every step of the step-size sweep at which any of ``labels`` ran, coarsest first."""
    return sorted(set().union(*(step_series(ctx, lab, "simulation.dt") for lab in labels)), reverse=True)


def _finest(series: dict[float, float]) -> tuple[float, float] | None:
    ok = [(dt, v) for dt, v in sorted(series.items()) if not math.isnan(v)]
    return ok[0] if ok else None


# --- Table 1 ---------------------------------------------------------------------------------


def table1_rows(ctx: Context) -> list[dict]:
    """One row per (experiment, controller) of the paper's printed torque norms, from the index."""
    rows = []
    for (study, label), paper in PAPER_TORQUE.items():
        r = ctx.representative(study, label)
        row = {"experiment": study, "controller": label, "paper": paper}
        if r is None:
            row.update(case="(not run)", status="missing")
            rows.append(row)
            continue
        row.update(case=r["case"], status=r["status"], run_id=r["run_id"], dt=_f(r["simulation.dt"]))
        for name, col in READINGS.items():
            ours, floor = _f(r[col]), _f(r[FLOORS[name]])
            row[f"ours_{name}"] = ours
            row[f"ratio_{name}"] = ours / paper
            row[f"floor_{name}"] = floor
            row[f"paper_over_floor_{name}"] = paper / floor
        row["metrics.max_abs_ee"], row["metrics.max_abs_ea"] = _f(r["metrics.max_abs_ee"]), _f(r["metrics.max_abs_ea"])
        if r["status"] == "ok":
            row.update(table1_distance(ctx, r))
        rows.append(row)
    return rows


TABLE1_COLUMNS = {
    "experiment": "experiment", "controller": "controller", "paper": "paper ||v||",
    "ours_integral": "ours, integral reading", "ratio_integral": "ours/paper (integral)",
    "ours_L2": "ours, L2 reading", "ratio_L2": "ours/paper (L2)",
    "metrics.max_abs_ee": f"max |e^e| {EW} [m]", "metrics.max_abs_ea": f"max |e^a| {EW} [1/rad]",
    "floor_integral": "A-optimal tracker, integral reading", "floor_L2": "A-optimal tracker, L2 reading",
    "paper_over_floor_integral": "paper/A-optimal (integral)", "paper_over_floor_L2": "paper/A-optimal (L2)",
    "least_set": "least-torque set", "over_least_integral": "ours/least-torque (integral)",
    "over_least_L2": "ours/least-torque (L2)",
    "dt": "dt [s]", "status": "status",
}


def table1(ctx: Context) -> Table:
    rows = [{TABLE1_COLUMNS[k]: v for k, v in r.items() if k in TABLE1_COLUMNS} for r in table1_rows(ctx)]
    return Table(list(TABLE1_COLUMNS.values()), rows,
                 f"Table 1. Torque norms over {TW} s: ours in both readings (docs/interpretation.md) beside the "
                 "paper's, the A-optimal perfect tracker (e = 0, e^a = 0), and ours over the least-torque floor of the "
                 "tightest constraint set the run's motion respects (section Torque floors)", key="table1")


def differences(ctx: Context) -> list[str]:
    """Plain statements of where Table 1 differs from the paper, each pointing to its evidence."""
    out = []
    rows = [r for r in table1_rows(ctx) if "ours_integral" in r]
    below = [r for r in rows if r["paper"] < r["floor_integral"]]
    if below:
        names = ", ".join(f"{r['controller']} {r['paper']:g}" for r in below)
        fl = below[0]["floor_integral"]
        ratios_l2 = [r["paper_over_floor_L2"] for r in rows]
        lo, hi = min(ratios_l2), max(ratios_l2)
        out.append(
            f"**Integral reading.** The paper's numbers ({names}) lie below the torque the A-optimal perfect tracker "
            f"needs in that reading, (1/2) int_1^9 ||tau*|| dt = {fl:.4g} (paper/A-optimal = "
            f"{', '.join(format(r['paper_over_floor_integral'], '.2f') for r in below)}). "
            "It is the inverse dynamics along the motion with e = 0 and e^a = 0, which the paper says its "
            "optimal controllers achieve, so it is the torque those controllers need once they track; the arm "
            "moves in a vertical plane, so gravity alone makes it large. A tracker on another self-motion "
            "(e^a != 0) needs a different torque, less or more (the least-torque floors below), so for the "
            "controllers without e^a = 0 it is a reference, not a bound; in that reading ours need "
            + ", ".join(f"{r['controller']} {r['ours_integral']:.4g}" for r in rows if r["controller"] not in
                        (C312, C329)) + ". The printed formula therefore cannot have produced the paper's numbers "
            "for the optimal controllers. In the L2 reading the A-optimal tracker needs "
            f"{below[0]['floor_L2']:.4g} and the paper's numbers are {lo:.2f}-{hi:.2f} times it: they are consistent "
            f"with the L2 reading, not with the formula printed beside them ({INTERPRETATION}, torque-norm row)."
            + least_torque_sentence(ctx, below)
        )
    for r in rows:
        label, paper = r["controller"], r["paper"]
        over = r["ours_integral"] / r["floor_integral"]
        text = (f"**{label}** ({r['experiment']}): ours {r['ours_integral']:.4g} (integral) / {r['ours_L2']:.4g} (L2) "
                f"against the paper's {paper:g}; ours is {over:.2f} x the A-optimal perfect tracker.")
        series = step_series(ctx, label, "metrics.torque_norm_l2")
        finest = _finest(series)
        if finest is not None and not math.isnan(r["dt"]):
            dt_f, v_f = finest
            change = (v_f - r["ours_L2"]) / r["ours_L2"]
            if dt_f < r["dt"] and abs(change) > 0.02:
                text += (f" It depends on the step: at dt = {dt_f:g} s the L2 reading is {v_f:.4g} "
                         f"(ours/paper {v_f / paper:.2f}), {abs(change):.0%} {'lower' if change < 0 else 'higher'} "
                         f"than at dt = {r['dt']:g} s (step-size sweep below).")
            elif dt_f < r["dt"]:
                text += f" It has converged in the step (L2 reading {v_f:.4g} at dt = {dt_f:g} s)."
                if abs(v_f / paper - 1) > 0.25:
                    text += " So the gap to the paper is not a step artefact; this report does not explain it."
        chat = _f(ctx.representative(r["experiment"], label)["metrics.chattering_index"])
        tv = floor_tv_rate(ctx, r["run_id"])
        if over > 1.3 and tv > 0 and chat > CHATTER_FACTOR * tv:  # tv = 0: the run ends before the error window
            text += (f" The excess over the A-optimal tracker is chattering: the total variation of v is {chat:.3g} "
                     f"N m/s over {EW}, {chat / tv:.2g} x the A-optimal perfect tracker's {tv:.3g} N m/s.")
        out.append(text)
    return out


# --- claims ----------------------------------------------------------------------------------


@dataclass
class Claim:
    claim: str
    source: str
    verdict: str  # "held" / "not held" / "no data"
    evidence: str


def _val(ctx: Context, study: str, label: str, col: str) -> float:
    r = ctx.representative(study, label)
    return math.nan if r is None or r["status"] != "ok" else _f(r[col])


def _both(a: float, b: float) -> bool:
    return not (math.isnan(a) or math.isnan(b))


def _step_compare(ctx: Context, la: str, lb: str, col: str) -> str:
    """'at dt = ...: a < b' for every step of the sweep where both ran."""
    sa, sb = step_series(ctx, la, col), step_series(ctx, lb, col)
    parts = []
    for dt in sorted(set(sa) & set(sb), reverse=True):
        a, b = sa[dt], sb[dt]
        if _both(a, b):
            parts.append(f"dt = {dt:g}: {a:.4g} {'<' if a < b else '>='} {b:.4g}")
        else:
            parts.append(f"dt = {dt:g}: {'diverged' if math.isnan(a) else fmt_num(a)} vs "
                         f"{'diverged' if math.isnan(b) else fmt_num(b)}")
    return "; ".join(parts)


def _steps_where(ctx: Context, test, cols: tuple[str, ...], labels: tuple[str, ...]) -> list[float]:
    """Steps of the sweep at which ``test(values)`` holds; values[label][col] for every label (all complete)."""
    series = {(lab, c): step_series(ctx, lab, c) for lab in labels for c in cols}
    dts = set.intersection(*(set(s) for s in series.values())) if series else set()
    out = []
    for dt in sorted(dts, reverse=True):
        vals = {lab: {c: series[(lab, c)][dt] for c in cols} for lab in labels}
        if all(not math.isnan(v) for d in vals.values() for v in d.values()) and test(vals):
            out.append(dt)
    return out


def _verdict(held: bool, default_dt: float, steps_held: list[float], steps_all: list[float]) -> str:
    """'held' / 'not held', qualified by the step-size sweep when it disagrees with the default step."""
    if not steps_all:
        return "held" if held else "not held"
    others = [dt for dt in steps_held if not math.isclose(dt, default_dt)]
    if held and len(steps_held) == len(steps_all):
        return "held"
    if held:
        fails = [dt for dt in steps_all if dt not in steps_held]
        return f"held at dt = {default_dt:g} s; not held at dt = {', '.join(f'{d:g}' for d in fails)} s"
    if others:
        return f"not held at dt = {default_dt:g} s; held at dt = {', '.join(f'{d:g}' for d in others)} s"
    return "not held"


@dataclass(frozen=True)
class ClaimSpec:
    """One of the paper's claims as data: what it says, where the paper says it, and how the store tests it.

    ``measure(ctx)`` reads the numbers the claim is judged on (None: its studies are not in the store);
    ``test(ctx, m)`` gives the verdict from them, ``evidence(ctx, m)`` the sentence that shows them. ``no_data``:
    the (source, evidence) of the row shown when ``measure`` finds nothing (None: the claim is left out).
    """

    claim: str
    source: str
    measure: Callable[[Context], dict[str, Any] | None]
    test: Callable[[Context, dict[str, Any]], str]
    evidence: Callable[[Context, dict[str, Any]], str]
    no_data: tuple[str, str] | None = None


def _readings(ctx: Context, study: str, a: str, b: str) -> dict[str, Any] | None:
    """Both torque-norm readings of ``a`` and ``b`` in ``study`` (None unless both L2 readings are there)."""
    m = {"a": {k: _val(ctx, study, a, c) for k, c in READINGS.items()},
         "b": {k: _val(ctx, study, b, c) for k, c in READINGS.items()}}
    return m if _both(m["a"]["L2"], m["b"]["L2"]) else None


def _lower_in_both(ctx: Context, m: dict[str, Any], study: str, a: str, b: str) -> str:
    """The verdict of "a has the lower torque norm than b" (both readings), qualified by the step sweep."""
    held = m["a"]["integral"] < m["b"]["integral"] and m["a"]["L2"] < m["b"]["L2"]
    test = lambda v: all(v[a][c] < v[b][c] for c in READINGS.values())  # noqa: E731
    steps_all = (_steps_where(ctx, lambda v: True, tuple(READINGS.values()), (a, b)) if study == "exp1"
                 else _steps_of(ctx, a, b))
    return _verdict(held, _val(ctx, study, a, "simulation.dt"),
                    _steps_where(ctx, test, tuple(READINGS.values()), (a, b)), steps_all)


def _a_torque_evidence(ctx: Context, m: dict[str, Any]) -> str:
    a, b = m["a"], m["b"]
    p312, p325 = PAPER_TORQUE[("exp1", C312)], PAPER_TORQUE[("exp1", C325)]
    ev = (f"exp1: {C312} {a['integral']:.4g} / {a['L2']:.4g} against {C325} {b['integral']:.4g} / {b['L2']:.4g} "
          f"(integral / L2), {1 - a['L2'] / b['L2']:.1%} lower in L2 (paper: {p312:g} vs {p325:g}, "
          f"{1 - p312 / p325:.0%}).")
    abl = ctx.study("ablation_objective")
    if len(abl):
        pairs = _objective_pairs(abl)
        if pairs:
            wins = sum(1 for w, wo in pairs if w < wo)
            ev += f" ablation_objective: lower with A at {wins} of {len(pairs)} X_hat errors (L2 reading)."
    step = _step_compare(ctx, C312, C325, "metrics.torque_norm_l2")
    return ev + (f" Step-size sweep (L2): {step}." if step else "")


def _ea_measure(ctx: Context) -> dict[str, Any] | None:
    m = {"with": _val(ctx, "exp1", C312, "metrics.max_abs_ea"),
         "without": _val(ctx, "exp1", C325, "metrics.max_abs_ea")}
    return m if _both(m["with"], m["without"]) else None


def _ea_test(ctx: Context, m: dict[str, Any]) -> str:
    held = m["with"] < TRACK_TOL and m["without"] >= TRACK_TOL and m["without"] > 10 * m["with"]
    return "held" if held else "not held"


def _ea_evidence(ctx: Context, m: dict[str, Any]) -> str:
    return f"max |e^a| over {EW}: {m['with']:.3g} with A ({C312}), {m['without']:.3g} without ({C325})."


def _beats_evidence(ctx: Context, m: dict[str, Any]) -> str:
    a, b = m["a"], m["b"]
    ev = (f"exp2 (dt = {_val(ctx, 'exp2', C329, 'simulation.dt'):g} s): {C329} {a['integral']:.4g} / "
          f"{a['L2']:.4g} against "
          f"{C45} {b['integral']:.4g} / {b['L2']:.4g} (integral / L2; paper: "
          f"{PAPER_TORQUE[('exp2', C329)]:g} vs {PAPER_TORQUE[('exp2', C45)]:g}).")
    step = _step_compare(ctx, C329, C45, "metrics.torque_norm_l2")
    if step:
        ev += (f" It depends on the step (L2): {step}. {C329} chatters at every step of the sweep (claim on "
               "chattering below); its torque norm reaches the A-optimal tracker's only at the finest steps.")
    return ev


def _ee_measure(ctx: Context) -> dict[str, Any] | None:
    ee = {lab: _val(ctx, "exp2", lab, "metrics.max_abs_ee") for lab in (C329, C45)}
    return ee if all(not math.isnan(v) for v in ee.values()) else None


def _track_test(ctx: Context, ee: dict[str, Any]) -> str:
    held = all(v < TRACK_TOL for v in ee.values())
    test = lambda v: all(v[lab]["metrics.max_abs_ee"] < TRACK_TOL for lab in (C329, C45))  # noqa: E731
    return _verdict(held, _val(ctx, "exp2", C329, "simulation.dt"),
                    _steps_where(ctx, test, ("metrics.max_abs_ee",), (C329, C45)), _steps_of(ctx, C329, C45))


def _track_evidence(ctx: Context, ee: dict[str, Any]) -> str:
    ev = f"max |e^e| over {EW} in exp2: {C329} {ee[C329]:.3g} m, {C45} {ee[C45]:.3g} m (bound {TOL} m)."
    fin = _finest(step_series(ctx, C329, "metrics.max_abs_ee"))
    return ev + (f" {C329} at dt = {fin[0]:g} s: {fin[1]:.3g} m." if fin is not None else "")


def _noise_measure(ctx: Context) -> dict[str, Any] | None:
    r = ctx.representative("exp3", C329)
    if r is None or r["status"] != "ok":
        return None
    from .data import group

    ts = ctx.ts(r["run_id"])
    sel = in_window(ts.index.to_numpy(float))
    return {"run": r, "ee": _f(r["metrics.max_abs_ee"]),
            "e_hat": float(np.linalg.norm(group(ts, "e_hat")[sel][:, :2], axis=1).max())}


def _noise_evidence(ctx: Context, m: dict[str, Any]) -> str:
    r = m["run"]
    ev = (f"exp3 ({r['uncertainty.noise.kind']} noise, scale {r['noise_level']:g}): true max |e^e| over {EW} = "
          f"{m['ee']:.3g} m; "
          f"the controller's estimate max ||e_hat^e|| = {m['e_hat']:.3g} m. The estimate is small, the true error "
          "follows the sensor's random walk (Fig. 10).")
    noise = ctx.study("ablation_noise")
    if len(noise):
        for lab in sorted(set(noise["label"]), key=label_order):
            sub = noise[(noise["label"] == lab) & (noise["status"] == "ok")]
            if len(sub):
                med = sub.groupby("noise_level")["metrics.max_abs_ee"].median()
                good = [lvl for lvl, v in med.items() if v < TRACK_TOL]
                ev += (f" ablation_noise, {lab}: median max |e^e| < {TOL} up to white-noise std "
                       f"{max(good):g}" if good else f" ablation_noise, {lab}: above {TOL} at every level")
                ev += "."
    return ev


def _chatter_measure(ctx: Context) -> dict[str, Any] | None:
    r = ctx.representative("exp2", C329)
    if r is None or r["status"] != "ok":
        return None
    return {"run": r, "tv": floor_tv_rate(ctx, r["run_id"]), "ci": _f(r["metrics.chattering_index"]),
            "smooth": step_series(ctx, C329, "metrics.chattering_index")}


def _chatter_test(ctx: Context, m: dict[str, Any]) -> str:
    limit = CHATTER_FACTOR * m["tv"]
    steps = [dt for dt, v in m["smooth"].items() if not math.isnan(v) and v <= limit]
    return _verdict(m["ci"] <= limit, _f(m["run"]["simulation.dt"]), steps, sorted(m["smooth"], reverse=True))


def _chatter_evidence(ctx: Context, m: dict[str, Any]) -> str:
    r, tv, ci, smooth = m["run"], m["tv"], m["ci"], m["smooth"]
    ev = (f"exp2: chattering index of {C329} {ci:.3g} N m/s over {EW}, against {CHATTER_FACTOR:g} x the "
          f"perfect tracker's {tv:.3g} N m/s.")
    if smooth:
        ev += " Step-size sweep: " + "; ".join(f"dt = {dt:g}: {'diverged' if math.isnan(v) else format(v, '.3g')}"
                                               for dt, v in sorted(smooth.items(), reverse=True)) + "."
    fin = _finest(step_series(ctx, C323, "metrics.chattering_index"))
    if fin is not None:
        # (c/a)(V + W + c') lambda_0 L / epsilon with the paper's gains; V + W + c' ~ 107 and L ~ 3e3 are
        # our magnitudes along the motion
        c_a = GAINS["controller[tsm].c"] / GAINS["uncertainty.bounds.a"]
        lam0, eps = GAINS["controller[tsm].differentiator.lambda0_e"], _f(r["controller.epsilon"])
        rate = f"{c_a * 107 * lam0 * 3e3 / eps:.1e}".replace("e+0", "e")
        ev += (f" The same boundary layer without the differentiators, {C323}, has {fin[1]:.3g} N m/s at dt = "
               f"{fin[0]:g}: the chattering comes with the differentiators (3.27)-(3.28). Discretised by "
               "explicit Euler, each step moves z_1 by lambda_0 L h with L = Lambda_max(||v|| + E) ~ 3e3, so "
               "inside the boundary layer v jumps by about (c/a)(V + W + c') lambda_0 L h / epsilon per step: "
               f"a total-variation rate (c/a)(V + W + c') lambda_0 L / epsilon ~ {c_a:g} * 107 * {lam0:g} * 3e3 "
               f"/ {eps:g} ~ {rate} N m/s that does not depend on h. A finer step shrinks the amplitude (hence "
               "the torque norm reaches the A-optimal tracker's), not the rate.")
    return ev


def _ea2_measure(ctx: Context) -> dict[str, Any] | None:
    ea = {lab: _val(ctx, "exp2", lab, "metrics.max_abs_ea") for lab in (C329, C45)}
    return ea if all(not math.isnan(v) for v in ea.values()) else None


def _accurate_test(ctx: Context, ee: dict[str, Any]) -> str:
    test = lambda v: v[C329]["metrics.max_abs_ee"] < v[C45]["metrics.max_abs_ee"]  # noqa: E731
    return _verdict(ee[C329] < ee[C45], _val(ctx, "exp2", C329, "simulation.dt"),
                    _steps_where(ctx, test, ("metrics.max_abs_ee",), (C329, C45)), _steps_of(ctx, C329, C45))


def _accurate_evidence(ctx: Context, ee: dict[str, Any]) -> str:
    return (f"max |e^e| over {EW}: {C329} {ee[C329]:.3g} m against {C45} {ee[C45]:.3g} m."
            + (f" Step-size sweep: {_step_compare(ctx, C329, C45, 'metrics.max_abs_ee')}."
               if step_series(ctx, C329, "metrics.max_abs_ee") else ""))


def _held(ok: bool) -> str:
    return "held" if ok else "not held"


# The paper's claims, one row each, in the order of the claims table.
CLAIMS: tuple[ClaimSpec, ...] = (
    ClaimSpec("The objective A lowers the torque norm", "Sec. 4, exp. 1, Figs 3, 6",
              lambda ctx: _readings(ctx, "exp1", C312, C325),
              lambda ctx, m: _lower_in_both(ctx, m, "exp1", C312, C325), _a_torque_evidence,
              no_data=("Sec. 4, exp. 1", "exp1 not in the store")),
    ClaimSpec("e^a is about 0 with A and not without it", "Sec. 4, exp. 1, Fig. 5", _ea_measure, _ea_test,
              _ea_evidence),
    ClaimSpec("(3.29)-(3.30) beats (4.5) on torque", "Sec. 4, exp. 2, Fig. 9",
              lambda ctx: _readings(ctx, "exp2", C329, C45),
              lambda ctx, m: _lower_in_both(ctx, m, "exp2", C329, C45), _beats_evidence),
    ClaimSpec(f"Both (3.29)-(3.30) and (4.5) track with |e^e| below {TOL}", "Sec. 4, exp. 2, Fig. 7", _ee_measure,
              _track_test, _track_evidence),
    ClaimSpec(f"Tracking stays good under noise (|e^e| below {TOL})", "Sec. 4, exp. 3, Figs 10-11", _noise_measure,
              lambda ctx, m: _held(m["ee"] < TRACK_TOL), _noise_evidence),
    ClaimSpec("(3.29)-(3.30) eliminates chattering", "Sec. 4, exp. 2 (its stated aim), Remark 5", _chatter_measure,
              _chatter_test, _chatter_evidence),
    ClaimSpec("(3.29)-(3.30) is practically optimal (e^a ~ 0), (4.5) is not", "Sec. 4, exp. 2, Fig. 8", _ea2_measure,
              lambda ctx, ea: _held(ea[C329] < TRACK_TOL <= ea[C45]),
              lambda ctx, ea: f"max |e^a| over {EW}: {C329} {ea[C329]:.3g}, {C45} {ea[C45]:.3g} (1/rad)."),
    ClaimSpec("(3.29)-(3.30) is more accurate than (4.5)", "Sec. 5 (conclusions)", _ee_measure, _accurate_test,
              _accurate_evidence),
)


def claims(ctx: Context) -> list[Claim]:
    """The paper's qualitative claims (``CLAIMS``) checked against the store."""
    out = []
    for spec in CLAIMS:
        m = spec.measure(ctx)
        if m is not None:
            out.append(Claim(spec.claim, spec.source, spec.test(ctx, m), spec.evidence(ctx, m)))
        elif spec.no_data is not None:
            out.append(Claim(spec.claim, spec.no_data[0], "no data", spec.no_data[1]))
    return out


def _objective_pairs(df: pd.DataFrame) -> list[tuple[float, float]]:
    """(torque with A, torque without A) at each X_hat error of the objective ablation (L2 reading)."""
    out = []
    for _, g in df[df["status"] == "ok"].groupby(["x_hat_error", "controller.switching"]):
        w = g[g["controller.objective"].astype(bool)]["metrics.torque_norm_l2"]
        wo = g[~g["controller.objective"].astype(bool)]["metrics.torque_norm_l2"]
        if len(w) and len(wo):
            out.append((float(w.median()), float(wo.median())))
    return out


def claims_table(items: list[Claim]) -> Table:
    rows = [{"claim": c.claim, "where": c.source, "verdict": c.verdict, "evidence (from the store)": c.evidence}
            for c in items]
    return Table(["claim", "where", "verdict", "evidence (from the store)"], rows,
                 "The paper's qualitative claims against our data", formats={}, key="claims")


def summary_section(ctx: Context) -> list[Block]:
    """Table 1, the statement of differences, and the claims."""
    blocks: list[Block] = [table1(ctx)]
    diffs = differences(ctx)
    if diffs:
        blocks += [Para("**Where we differ from the paper, and why.**"), Bullets(diffs)]
    else:
        blocks.append(Para("Table 1 is empty: experiments 1 and 2 are not in the store."))
    blocks.append(claims_table(claims(ctx)))
    return blocks
