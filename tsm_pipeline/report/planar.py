"""Planar arms of any n on the generic core (issue 21): the metrics against n, the generic 3R against the closed form.

The study ``planar_arms`` runs the TSM variants on planar arms of n = 3, 4, 5, 7 joints (``robot: {kind: planar}``,
the generic serial core) and on the paper's arm given by the 3R's physical parameters (the closed-form kernels).
Three parts, all read from the index:

- the metrics against n, per controller, with the cost per control step of each run (its simulation wall time
  over its steps: measured on the machine and at the load the runs had; ``benchmarks/bench_serial_loop.py`` gives
  the figures of an idle machine side by side);
- the generic 3R against the closed-form 3R, metric by metric (two implementations of one model);
- a figure of the metrics and the cost per step against n.
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from .catalog import TOL, controller_color
from .doc import Block, Bullets, Figure, Para, Table
from .floors import arm_floors_blocks
from .runs import Context
from .tables import metric_header

STUDY = "planar_arms"
METRICS = ("metrics.max_abs_ee", "metrics.max_abs_ea", "metrics.torque_norm_l2", "metrics.chattering_index",
           "metrics.peak_torque")
US = "cost per step [us]"
FLOOR, OVER_FLOOR = "metrics.floor_torque_norm_l2", "L2 / A-optimal tracker's"
SPARE_COLORS = ("#000000", "#e377c2", "#7f7f7f")  # black, pink, grey (matplotlib's tab10)


def arm_columns(df: pd.DataFrame) -> pd.DataFrame:
    """``df`` with n (joints), r = n - 2 (the degree of redundancy of the planar position task), the core (generic
    or closed form) and the cost per control step [us] of each run."""
    lengths = [c for c in df.columns if c.startswith("robot.links[") and c.endswith("].length")]
    planar = df["robot.kind"].eq("planar") if "robot.kind" in df else pd.Series(False, index=df.index)
    n = df[lengths].notna().sum(axis=1) if lengths else pd.Series(0, index=df.index)
    n = n.where(planar, 3).astype(int)
    steps = pd.to_numeric(df["steps"], errors="coerce")
    us = 1e6 * pd.to_numeric(df["sim_wall_time"], errors="coerce") / steps.where(steps > 0)
    return df.assign(n=n, r=n - 2, core=np.where(planar, "generic", "closed form"), **{US: us})


def _rows(df: pd.DataFrame) -> list[dict]:
    rows = []
    for (core, n, label), g in df.groupby(["core", "n", "label"], sort=False):
        row = {"n": int(n), "r": int(n) - 2, "core": core, "controller": label,
               "status": ", ".join(sorted(set(g["status"])))}
        for m in METRICS:
            row[metric_header(m, df)] = float(g[m].iloc[0])
        if FLOOR in g:  # the arm's own A-optimal perfect tracker (sim.floor, sim.serial_floor)
            row[OVER_FLOOR] = float(g["metrics.torque_norm_l2"].iloc[0]) / float(g[FLOOR].iloc[0])
        row[US] = float(g[US].iloc[0])
        rows.append(row)
    return sorted(rows, key=lambda r: (r["core"] != "closed form", r["n"], r["controller"]))


def _cores(df: pd.DataFrame) -> list[dict]:
    """Per controller: the relative difference of each metric of the generic 3R from the closed-form 3R."""
    three = df[df["n"] == 3]
    rows = []
    for label, g in three.groupby("label", sort=False):
        gen, cf = g[g["core"] == "generic"], g[g["core"] == "closed form"]
        if not len(gen) or not len(cf):
            continue
        row = {"controller": label}
        for m in METRICS:
            a, b = float(gen[m].iloc[0]), float(cf[m].iloc[0])
            row[metric_header(m, df)] = abs(a - b) / abs(b) if b else math.nan
        row["cost per step, generic / closed form"] = float(gen[US].iloc[0]) / float(cf[US].iloc[0])
        rows.append(row)
    return rows


def distinct_colors(labels: list[str]) -> dict[str, str]:
    """Each label's controller colour, or, where an earlier label has it (two variants of one controller, e.g.
    "osc" and "osc K_p=1e+04", share osc's), the next of ``SPARE_COLORS``, which no controller of the catalog has."""
    out: dict[str, str] = {}
    spare = iter(SPARE_COLORS)
    for label in labels:
        c = controller_color(label)
        while c in out.values():
            c = next(spare)
        out[label] = c
    return out


def draw_planar(df: pd.DataFrame, headers: dict[str, str]):
    """2 x 2: max |e^e|, the L2 torque norm, the chattering index and the cost per step against n, one line per
    controller on the generic core; the closed-form 3R as open markers."""
    fig, axes = plt.subplots(2, 2, figsize=(8.4, 6.0))
    panels = ("metrics.max_abs_ee", "metrics.torque_norm_l2", "metrics.chattering_index", US)
    colors = distinct_colors(sorted(set(df["label"])))
    for ax, m in zip(axes.ravel(), panels, strict=True):
        for label, g in df.groupby("label", sort=True):
            c = colors[label]
            gen = g[g["core"] == "generic"].sort_values("n")
            ax.plot(gen["n"], gen[m], "o-", color=c, label=label)
            cf = g[g["core"] == "closed form"]
            ax.plot(cf["n"], cf[m], "s", color=c, mfc="white", ms=9)
        ax.set_yscale("log")
        ax.set_xticks(sorted(set(df["n"])))
        ax.set_xlabel("n (joints)")
        ax.set_ylabel(headers.get(m, m), fontsize=8)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("Each controller against the number of joints n (generic core; open squares: closed-form 3R)")
    return fig


def planar_section(ctx: Context) -> list[Block]:
    """The planar-arms study's own part (module docstring)."""
    df = ctx.study(STUDY)
    if not len(df):
        return []
    df = arm_columns(df)
    ok = df[df["status"] == "ok"]
    headers = {m: metric_header(m, df) for m in METRICS} | {US: US}
    shown = [*list(headers.values())[:len(METRICS)], *([OVER_FLOOR] if FLOOR in df else []), US]
    blocks: list[Block] = [Para(
        f"**The controllers on arms of n = {', '.join(str(n) for n in sorted(set(df['n'])))} joints.** The planar "
        "arms run on the generic serial core (Featherstone's RNEA and CRBA, the extended task over n with N the "
        "generalised cross product for r = 1 and the reduced-gradient basis for r > 1, docs/interpretation.md); "
        "the closed-form 3R is the paper's arm with the same physical parameters. Each run's cost per step is its "
        "simulation wall time over its control steps, measured at the load the runs had.")]
    table = Table(["n", "r", "core", "controller", "status", *shown], _rows(df),
                  "Every run of the study: the metrics against n, the L2 torque norm over the A-optimal perfect "
                  "tracker's of the same arm (e = 0, e^a = 0 along the circle: sim.serial_floor), and the cost per "
                  "control step", key="planar_arms")
    blocks.append(table)
    cores = _cores(df)
    if cores:
        blocks.append(Table(list(cores[0]), cores, "The generic 3R against the closed-form 3R: the relative "
                            "difference |generic - closed form| / |closed form| of each metric, and the ratio of "
                            "the costs per step", key="planar_cores",
                            formats={h: (lambda v: f"{v:.1e}") for h in headers.values()}))
    if len(ok):
        png = ctx.figure("planar_arms", draw_planar, ok[["label", "core", "n", *METRICS, US]].reset_index(drop=True),
                         headers)
        blocks.append(Figure([png], "Max |e^e|, the L2 torque norm, the chattering index and the cost per step "
                             "against n, per controller; open squares: the closed-form 3R.", key="planar_arms"))
    blocks.append(Bullets(findings(df)))
    return blocks + arm_floors_blocks(ctx, STUDY)  # each planar arm's least-torque floors (--compute-floors)


def findings(df: pd.DataFrame) -> list[str]:
    """What the table says: who tracks within the tolerance, the two cores' agreement, the cost growth with n."""
    out = []
    ee = "metrics.max_abs_ee"
    ok = df[df["status"] == "ok"]
    within = ok[ok[ee] <= float(TOL)]
    per_n = ", ".join(f"n = {n}: {int((within['n'] == n).sum())} of {int((df['n'] == n).sum())}"
                      for n in sorted(set(df["n"])))
    out.append(f"{len(within)} of {len(df)} runs track within {TOL} m over the error window ({per_n}).")
    cores = _cores(df)
    if cores:
        heads = [metric_header(m, df) for m in METRICS]
        worst = {row["controller"]: float(np.nanmax([row[h] for h in heads])) for row in cores}
        agree = ", ".join(f"{label} to {w:.1e}" for label, w in worst.items())
        out.append(f"The generic 3R reproduces the closed form's metrics (largest relative difference): {agree}. A "
                   "law that switches at every step (the unit vector (3.12), or a layer thinner than its s) lets the "
                   "last bits of each core decide each switch, so the two runs part and agree only as two samples "
                   "of the same chattering; the boundary layer (3.23) keeps them together. Cost per step "
                   f"{min(r['cost per step, generic / closed form'] for r in cores):.2f}x to "
                   f"{max(r['cost per step, generic / closed form'] for r in cores):.2f}x the closed form's.")
    gen = ok[ok["core"] == "generic"].groupby("n")[US].median()
    if len(gen) >= 2:
        out.append(f"The median cost per step on the generic core grows from {gen.iloc[0]:.2f} us at n = "
                   f"{gen.index[0]} to {gen.iloc[-1]:.2f} us at n = {gen.index[-1]} "
                   f"({gen.iloc[-1] / gen.iloc[0]:.2f}x), at the load these runs had.")
    return out
