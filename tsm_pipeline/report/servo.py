"""The servo-rate study (issue 12): does "chattering-free" survive a 1-10 kHz torque loop?

Reads the ``servo_rate`` study: each case (a paper controller and a discretisation of its switching
and differentiators) at each control rate, without and with hardware effects. Figures against the
control rate; per rate the claims "chattering-free" (a chattering index within ``CHATTER_FACTOR`` x
that of the paper's smooth boundary-layer run (3.13),(3.23) at 100 kHz) and "tracks to 1e-3"
(max |e^e| over the error window <= the paper's tolerance), held or not. Hooked into the report by
``build.SECTIONS`` only; everything else is here.
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from .catalog import EW, TRACK_TOL
from .claims import bound_claims
from .doc import Block, Figure, Para, Table
from .runs import Context
from .style import report_style, save

STUDY = "servo_rate"
CHATTER_FACTOR = 10.0  # "chattering-free": within 10 x the smooth boundary-layer run at 100 kHz (issue 12)
REFERENCE_CASE = "eq3.13-3.23"  # the paper's (3.13),(3.23) at the finest rate, ideal hardware
CHAT, EE = "metrics.chattering_index", "metrics.max_abs_ee"  # columns of the store's index
PANELS = ((CHAT, "chattering index [N m/s]"), (EE, f"max |e^e| over {EW} s [m]"),
          ("metrics.torque_norm_integral", "torque norm, integral reading"),
          ("metrics.torque_norm_l2", "torque norm, L2 reading"))


def servo_frame(df: pd.DataFrame) -> pd.DataFrame:
    """The study's rows with ``rate_kHz`` (1 / control period) and ``hardware`` ("ideal" or "servo")."""
    out = df.copy()
    out["rate_kHz"] = (1e-3 / pd.to_numeric(out["simulation.control_period"])).round(3)
    delay = pd.to_numeric(out.get("hardware.delay", pd.Series(0, index=out.index))).fillna(0)
    out["hardware"] = np.where(delay > 0, "servo", "ideal")
    return out


def reference_chattering(df: pd.DataFrame) -> float:
    """Chattering index of the paper's (3.13),(3.23) at the finest rate with ideal hardware [N m/s]."""
    ref = df[(df["case"] == REFERENCE_CASE) & (df["hardware"] == "ideal") & (df["status"] == "ok")]
    return float(ref.sort_values("rate_kHz")[CHAT].iloc[-1]) if len(ref) else math.nan


def _plant_steps(df: pd.DataFrame) -> str:
    """The RK4 steps of the study, e.g. "dt = 1e-05, 5e-05 s"."""
    steps = sorted(pd.to_numeric(df["simulation.dt"]).unique())
    return "dt = " + ", ".join(f"{x:g}" for x in steps) + " s"


def rate_figure(ctx: Context, df: pd.DataFrame, hardware: str) -> str:
    """Four panels against the control rate, one line per case; crosses on the axis: diverged runs."""
    sub = df[df["hardware"] == hardware]
    cases = list(dict.fromkeys(sub["case"]))
    styles = ctx.styles(STUDY)  # each case as in the study's other figures
    with report_style():
        fig = plt.figure(figsize=(9.0, 8.4))
        grid = fig.add_gridspec(3, 2, height_ratios=(1.0, 1.0, 0.42))
        axes = np.array([[fig.add_subplot(grid[r, c]) for c in range(2)] for r in range(2)])
        key = fig.add_subplot(grid[2, :])
        key.axis("off")
        for ax, (metric, label) in zip(axes.ravel(), PANELS, strict=True):
            for case in cases:
                rows = sub[sub["case"] == case].sort_values("rate_kHz")
                ok = rows[rows["status"] == "ok"]
                look = styles[case]
                ax.loglog(ok["rate_kHz"], ok[metric], look.dash, marker=look.marker, ms=4, color=look.color,
                          label=case)
                bad = rows[rows["status"] != "ok"]
                if len(bad):
                    ax.plot(bad["rate_kHz"], np.full(len(bad), 0.03), "x", color=look.color, ms=8, mew=2,
                            transform=ax.get_xaxis_transform())
            ax.set_xlabel("control rate [kHz]")
            ax.set_ylabel(label)
        ref = reference_chattering(df)
        axes[0, 0].axhline(CHATTER_FACTOR * ref, color="k", lw=0.8, ls=":")
        axes[0, 1].axhline(TRACK_TOL, color="k", lw=0.8, ls=":")
        key.legend(*axes[0, 0].get_legend_handles_labels(), loc="center", ncol=3, fontsize=7, frameon=False)
        fig.suptitle(f"Servo rate, {hardware} hardware: metrics against the control rate ({_plant_steps(df)})")
        stem = f"servo_rate_{hardware}"
        ctx.figures.append(stem)
        return save(fig, ctx.fig_dir, stem)


def _limits(ref_chatter: float) -> dict[str, float]:
    """Each per-run claim's limit in this study (``report.claims``' bounds): chattering-free relative to the
    reference run (``CHATTER_FACTOR`` x its chattering index), the others their declared limit."""
    return {c.bound.mark: CHATTER_FACTOR * ref_chatter if c.bound.limit is None else c.bound.limit
            for c in bound_claims()}


def claim_rows(df: pd.DataFrame, ref_chatter: float) -> list[dict]:
    """Per case and hardware: at each rate one letter per claim with a per-run bound (``report.claims``: "T"
    tracks to 1e-3, "C" chattering-free), "-" where it is not held, "x" when the run diverged."""
    rows = []
    rates = sorted(df["rate_kHz"].unique())
    limits = _limits(ref_chatter)
    bounds = [c.bound for c in bound_claims()]
    for (case, hw), sub in df.groupby(["case", "hardware"], sort=False):
        row: dict = {"case": case, "hardware": hw}
        for rate in rates:
            r = sub[sub["rate_kHz"] == rate]
            if not len(r):
                row[f"{rate:g} kHz"] = ""
                continue
            r = r.iloc[0]
            row[f"{rate:g} kHz"] = ("x" if r["status"] != "ok" else
                                    "".join(b.mark if r[b.metric] <= limits[b.mark] else "-" for b in bounds))
        rows.append(row)
    return rows


def servo_section(ctx: Context) -> list[Block]:
    df = ctx.study(STUDY)
    if not len(df):
        return []
    df = servo_frame(df)
    ref = reference_chattering(df)
    figures = [rate_figure(ctx, df, hw) for hw in ("ideal", "servo") if (df["hardware"] == hw).any()]
    rows = claim_rows(df, ref)
    limits = _limits(ref)
    marks = "; ".join(f"{c.bound.mark} = {c.text} ({c.bound.metric.removeprefix('metrics.')} <= "
                      f"{limits[c.bound.mark]:.3g}" + (f", {CHATTER_FACTOR:g} x the paper's (3.13),(3.23) at 100 kHz"
                                                       if c.bound.limit is None else "") + f"; {c.source})"
                      for c in bound_claims())
    table = Table(list(rows[0]), rows, f"The claims per control rate, over {EW} s: {marks}; - = not held, "
                  "x = diverged", key="servo_claims",
                  formats={c: str for c in rows[0]})
    lead = Para("A real torque loop runs at 1-10 kHz. Each case is a paper controller with a discretisation of its "
                "switching (boundary layer (3.23) or the implicit Euler step of Acary and Brogliato) and of its "
                "differentiators (explicit Euler, implicit, semi-implicit, eigenvalue-based), run at each control "
                f"rate with the plant integrated by RK4 ({_plant_steps(df)}); 'servo' hardware adds a 2^17-count "
                "encoder, the "
                "torque limit and one control period of delay. The b cases sweep the nominal gain of the implicit "
                "switching. Each case has its colour, line style and marker of the study's other figures; dotted: the "
                "thresholds of the claims.")
    return [lead, Figure(figures, f"Chattering index, max |e^e| over {EW} s and both torque-norm readings against "
                                  "the control rate, without (left) and with (right) hardware effects; crosses on "
                                  "the axis: diverged runs.", key="servo_rate"), table]
