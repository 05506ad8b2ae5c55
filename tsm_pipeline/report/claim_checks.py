"""How the store tests the paper's claims on its experiments: the readings, verdicts and evidence sentences.

Each claim of ``report.claims.CLAIMS`` that the paper's experiments (exp1-exp3, the step-size sweep and the
ablations) can test names three functions of this module: ``measure(ctx)`` reads the numbers it is judged on
(None: its studies are not in the store), ``test(ctx, m)`` gives the verdict, ``evidence(ctx, m)`` the sentence
that shows them. A verdict is qualified by the step-size sweep where the sweep disagrees with the default step.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from ..paper import GAINS
from .catalog import C45, C312, C323, C325, C329, EW, PAPER_TORQUE, TOL, TRACK_TOL, in_window, label_order
from .doc import fmt_num
from .runs import Context
from .stepsize import CHATTER_FACTOR, floor_tv_rate

READINGS = {"integral": "metrics.torque_norm_integral", "L2": "metrics.torque_norm_l2"}


def as_float(x) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def step_series(ctx: Context, label: str, metric: str) -> dict[float, float]:
    """dt -> metric of ``label`` in the step_size study (complete runs only; NaN for diverged ones)."""
    df = ctx.study("step_size")
    cols = list(dict.fromkeys(["simulation.dt", "status", metric]))  # only these: the index is hundreds wide
    rows = df.loc[df["label"] == label, cols].sort_values("simulation.dt", kind="stable")
    return {float(r["simulation.dt"]): as_float(r[metric]) if r["status"] == "ok" else math.nan
            for r in rows.to_dict("records")}


def steps_of(ctx: Context, *labels: str) -> list[float]:
    """Every step of the step-size sweep at which any of ``labels`` ran, coarsest first."""
    return sorted(set().union(*(step_series(ctx, lab, "simulation.dt") for lab in labels)), reverse=True)


def finest(series: dict[float, float]) -> tuple[float, float] | None:
    ok = [(dt, v) for dt, v in sorted(series.items()) if not math.isnan(v)]
    return ok[0] if ok else None


def _val(ctx: Context, study: str, label: str, col: str) -> float:
    r = ctx.representative(study, label)
    return math.nan if r is None or r["status"] != "ok" else as_float(r[col])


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


def readings(ctx: Context, study: str, a: str, b: str) -> dict[str, Any] | None:
    """Both torque-norm readings of ``a`` and ``b`` in ``study`` (None unless both L2 readings are there)."""
    m = {"a": {k: _val(ctx, study, a, c) for k, c in READINGS.items()},
         "b": {k: _val(ctx, study, b, c) for k, c in READINGS.items()}}
    return m if _both(m["a"]["L2"], m["b"]["L2"]) else None


def lower_in_both(ctx: Context, m: dict[str, Any], study: str, a: str, b: str) -> str:
    """The verdict of "a has the lower torque norm than b" (both readings), qualified by the step sweep."""
    held = m["a"]["integral"] < m["b"]["integral"] and m["a"]["L2"] < m["b"]["L2"]
    test = lambda v: all(v[a][c] < v[b][c] for c in READINGS.values())  # noqa: E731
    steps_all = (_steps_where(ctx, lambda v: True, tuple(READINGS.values()), (a, b)) if study == "exp1"
                 else steps_of(ctx, a, b))
    return _verdict(held, _val(ctx, study, a, "simulation.dt"),
                    _steps_where(ctx, test, tuple(READINGS.values()), (a, b)), steps_all)


def a_torque_evidence(ctx: Context, m: dict[str, Any]) -> str:
    a, b = m["a"], m["b"]
    p312, p325 = PAPER_TORQUE[("exp1", C312)], PAPER_TORQUE[("exp1", C325)]
    ev = (f"exp1: {C312} {a['integral']:.4g} / {a['L2']:.4g} against {C325} {b['integral']:.4g} / {b['L2']:.4g} "
          f"(integral / L2), {1 - a['L2'] / b['L2']:.1%} lower in L2 (paper: {p312:g} vs {p325:g}, "
          f"{1 - p312 / p325:.0%}).")
    abl = ctx.study("ablation_objective")
    if len(abl):
        pairs = objective_pairs(abl)
        if pairs:
            wins = sum(1 for w, wo in pairs if w < wo)
            ev += f" ablation_objective: lower with A at {wins} of {len(pairs)} X_hat errors (L2 reading)."
    step = _step_compare(ctx, C312, C325, "metrics.torque_norm_l2")
    return ev + (f" Step-size sweep (L2): {step}." if step else "")


def ea_measure(ctx: Context) -> dict[str, Any] | None:
    m = {"with": _val(ctx, "exp1", C312, "metrics.max_abs_ea"),
         "without": _val(ctx, "exp1", C325, "metrics.max_abs_ea")}
    return m if _both(m["with"], m["without"]) else None


def ea_test(ctx: Context, m: dict[str, Any]) -> str:
    held = m["with"] < TRACK_TOL and m["without"] >= TRACK_TOL and m["without"] > 10 * m["with"]
    return "held" if held else "not held"


def ea_evidence(ctx: Context, m: dict[str, Any]) -> str:
    return f"max |e^a| over {EW}: {m['with']:.3g} with A ({C312}), {m['without']:.3g} without ({C325})."


def beats_evidence(ctx: Context, m: dict[str, Any]) -> str:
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


def ee_measure(ctx: Context) -> dict[str, Any] | None:
    ee = {lab: _val(ctx, "exp2", lab, "metrics.max_abs_ee") for lab in (C329, C45)}
    return ee if all(not math.isnan(v) for v in ee.values()) else None


def track_test(ctx: Context, ee: dict[str, Any]) -> str:
    held = all(v < TRACK_TOL for v in ee.values())
    test = lambda v: all(v[lab]["metrics.max_abs_ee"] < TRACK_TOL for lab in (C329, C45))  # noqa: E731
    return _verdict(held, _val(ctx, "exp2", C329, "simulation.dt"),
                    _steps_where(ctx, test, ("metrics.max_abs_ee",), (C329, C45)), steps_of(ctx, C329, C45))


def track_evidence(ctx: Context, ee: dict[str, Any]) -> str:
    ev = f"max |e^e| over {EW} in exp2: {C329} {ee[C329]:.3g} m, {C45} {ee[C45]:.3g} m (bound {TOL} m)."
    fin = finest(step_series(ctx, C329, "metrics.max_abs_ee"))
    return ev + (f" {C329} at dt = {fin[0]:g} s: {fin[1]:.3g} m." if fin is not None else "")


def noise_measure(ctx: Context) -> dict[str, Any] | None:
    r = ctx.representative("exp3", C329)
    if r is None or r["status"] != "ok":
        return None
    from .data import group

    ts = ctx.ts(r["run_id"])
    sel = in_window(ts.index.to_numpy(float))
    return {"run": r, "ee": as_float(r["metrics.max_abs_ee"]),
            "e_hat": float(np.linalg.norm(group(ts, "e_hat")[sel][:, :2], axis=1).max())}


def noise_evidence(ctx: Context, m: dict[str, Any]) -> str:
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


def chatter_measure(ctx: Context) -> dict[str, Any] | None:
    r = ctx.representative("exp2", C329)
    if r is None or r["status"] != "ok":
        return None
    return {"run": r, "tv": floor_tv_rate(ctx, r["run_id"]), "ci": as_float(r["metrics.chattering_index"]),
            "smooth": step_series(ctx, C329, "metrics.chattering_index")}


def chatter_test(ctx: Context, m: dict[str, Any]) -> str:
    limit = CHATTER_FACTOR * m["tv"]
    steps = [dt for dt, v in m["smooth"].items() if not math.isnan(v) and v <= limit]
    return _verdict(m["ci"] <= limit, as_float(m["run"]["simulation.dt"]), steps, sorted(m["smooth"], reverse=True))


def chatter_evidence(ctx: Context, m: dict[str, Any]) -> str:
    r, tv, ci, smooth = m["run"], m["tv"], m["ci"], m["smooth"]
    ev = (f"exp2: chattering index of {C329} {ci:.3g} N m/s over {EW}, against {CHATTER_FACTOR:g} x the "
          f"perfect tracker's {tv:.3g} N m/s.")
    if smooth:
        ev += " Step-size sweep: " + "; ".join(f"dt = {dt:g}: {'diverged' if math.isnan(v) else format(v, '.3g')}"
                                               for dt, v in sorted(smooth.items(), reverse=True)) + "."
    fin = finest(step_series(ctx, C323, "metrics.chattering_index"))
    if fin is not None:
        # (c/a)(V + W + c') lambda_0 L / epsilon with the paper's gains; V + W + c' ~ 107 and L ~ 3e3 are
        # our magnitudes along the motion
        c_a = GAINS["controller[tsm].c"] / GAINS["uncertainty.bounds.a"]
        lam0, eps = GAINS["controller[tsm].differentiator.lambda0_e"], as_float(r["controller.epsilon"])
        rate = f"{c_a * 107 * lam0 * 3e3 / eps:.1e}".replace("e+0", "e")
        ev += (f" The same boundary layer without the differentiators, {C323}, has {fin[1]:.3g} N m/s at dt = "
               f"{fin[0]:g}: the chattering comes with the differentiators (3.27)-(3.28). Discretised by "
               "explicit Euler, each step moves z_1 by lambda_0 L h with L = Lambda_max(||v|| + E) ~ 3e3, so "
               "inside the boundary layer v jumps by about (c/a)(V + W + c') lambda_0 L h / epsilon per step: "
               f"a total-variation rate (c/a)(V + W + c') lambda_0 L / epsilon ~ {c_a:g} * 107 * {lam0:g} * 3e3 "
               f"/ {eps:g} ~ {rate} N m/s that does not depend on h. A finer step shrinks the amplitude (hence "
               "the torque norm reaches the A-optimal tracker's), not the rate.")
    return ev


def ea2_measure(ctx: Context) -> dict[str, Any] | None:
    ea = {lab: _val(ctx, "exp2", lab, "metrics.max_abs_ea") for lab in (C329, C45)}
    return ea if all(not math.isnan(v) for v in ea.values()) else None


def accurate_test(ctx: Context, ee: dict[str, Any]) -> str:
    test = lambda v: v[C329]["metrics.max_abs_ee"] < v[C45]["metrics.max_abs_ee"]  # noqa: E731
    return _verdict(ee[C329] < ee[C45], _val(ctx, "exp2", C329, "simulation.dt"),
                    _steps_where(ctx, test, ("metrics.max_abs_ee",), (C329, C45)), steps_of(ctx, C329, C45))


def accurate_evidence(ctx: Context, ee: dict[str, Any]) -> str:
    return (f"max |e^e| over {EW}: {C329} {ee[C329]:.3g} m against {C45} {ee[C45]:.3g} m."
            + (f" Step-size sweep: {_step_compare(ctx, C329, C45, 'metrics.max_abs_ee')}."
               if step_series(ctx, C329, "metrics.max_abs_ee") else ""))


def _held(ok: bool) -> str:
    return "held" if ok else "not held"


def a_torque_measure(ctx: Context) -> dict[str, Any] | None:
    return readings(ctx, "exp1", C312, C325)


def a_torque_test(ctx: Context, m: dict[str, Any]) -> str:
    return lower_in_both(ctx, m, "exp1", C312, C325)


def beats_measure(ctx: Context) -> dict[str, Any] | None:
    return readings(ctx, "exp2", C329, C45)


def beats_test(ctx: Context, m: dict[str, Any]) -> str:
    return lower_in_both(ctx, m, "exp2", C329, C45)


def noise_test(ctx: Context, m: dict[str, Any]) -> str:
    return _held(m["ee"] < TRACK_TOL)


def ea2_test(ctx: Context, ea: dict[str, Any]) -> str:
    return _held(ea[C329] < TRACK_TOL <= ea[C45])


def ea2_evidence(ctx: Context, ea: dict[str, Any]) -> str:
    return f"max |e^a| over {EW}: {C329} {ea[C329]:.3g}, {C45} {ea[C45]:.3g} (1/rad)."


def objective_pairs(df: pd.DataFrame) -> list[tuple[float, float]]:
    """(torque with A, torque without A) at each X_hat error of the objective ablation (L2 reading)."""
    out = []
    for _, g in df[df["status"] == "ok"].groupby(["x_hat_error", "controller.switching"]):
        w = g[g["controller.objective"].astype(bool)]["metrics.torque_norm_l2"]
        wo = g[~g["controller.objective"].astype(bool)]["metrics.torque_norm_l2"]
        if len(w) and len(wo):
            out.append((float(w.median()), float(wo.median())))
    return out
