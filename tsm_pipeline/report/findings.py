"""Table 1 (torque norms beside the paper's), where we differ from the paper, and the paper's claims
(``report.claims``) on its experiments."""

from __future__ import annotations

import math

from .catalog import C312, C329, EW, INTERPRETATION, PAPER_TORQUE, TW
from .claim_checks import READINGS, as_float, finest, step_series
from .claims import claims_table, experiment_verdicts
from .doc import Block, Bullets, Para, Table
from .floors import least_torque_sentence, table1_distance
from .runs import Context
from .stepsize import CHATTER_FACTOR, floor_tv_rate

FLOORS = {"integral": "metrics.floor_torque_norm_integral", "L2": "metrics.floor_torque_norm_l2"}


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
        row.update(case=r["case"], status=r["status"], run_id=r["run_id"], dt=as_float(r["simulation.dt"]))
        for name, col in READINGS.items():
            ours, floor = as_float(r[col]), as_float(r[FLOORS[name]])
            row[f"ours_{name}"] = ours
            row[f"ratio_{name}"] = ours / paper
            row[f"floor_{name}"] = floor
            row[f"paper_over_floor_{name}"] = paper / floor
        for col in ("metrics.max_abs_ee", "metrics.max_abs_ea"):
            row[col] = as_float(r[col])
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
        at_finest = finest(series)
        if at_finest is not None and not math.isnan(r["dt"]):
            dt_f, v_f = at_finest
            change = (v_f - r["ours_L2"]) / r["ours_L2"]
            if dt_f < r["dt"] and abs(change) > 0.02:
                text += (f" It depends on the step: at dt = {dt_f:g} s the L2 reading is {v_f:.4g} "
                         f"(ours/paper {v_f / paper:.2f}), {abs(change):.0%} {'lower' if change < 0 else 'higher'} "
                         f"than at dt = {r['dt']:g} s (step-size sweep below).")
            elif dt_f < r["dt"]:
                text += f" It has converged in the step (L2 reading {v_f:.4g} at dt = {dt_f:g} s)."
                if abs(v_f / paper - 1) > 0.25:
                    text += " So the gap to the paper is not a step artefact; this report does not explain it."
        chat = as_float(ctx.representative(r["experiment"], label)["metrics.chattering_index"])
        tv = floor_tv_rate(ctx, r["run_id"])
        if over > 1.3 and tv > 0 and chat > CHATTER_FACTOR * tv:  # tv = 0: the run ends before the error window
            text += (f" The excess over the A-optimal tracker is chattering: the total variation of v is {chat:.3g} "
                     f"N m/s over {EW}, {chat / tv:.2g} x the A-optimal perfect tracker's {tv:.3g} N m/s.")
        out.append(text)
    return out


def summary_section(ctx: Context) -> list[Block]:
    """Table 1, the statement of differences, and the claims."""
    blocks: list[Block] = [table1(ctx)]
    diffs = differences(ctx)
    if diffs:
        blocks += [Para("**Where we differ from the paper, and why.**"), Bullets(diffs)]
    else:
        blocks.append(Para("Table 1 is empty: experiments 1 and 2 are not in the store."))
    blocks.append(claims_table(experiment_verdicts(ctx)))
    return blocks
