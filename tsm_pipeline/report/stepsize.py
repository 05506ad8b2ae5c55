"""The integration step: metrics against dt, convergence, and where each controller chatters or diverges."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .ablations import _labels
from .catalog import EW, WINDOW, in_window
from .data import group
from .doc import Block, Para, Table, fmt_pct
from .runs import Context
from .tables import status_text

CONV_METRICS = {"metrics.torque_norm_l2": "torque (L2)", "metrics.torque_norm_integral": "torque (integral)",
                "metrics.max_abs_ee": "max |e^e|"}
CONVERGED = 0.01  # relative change between the two finest steps
CHATTER_FACTOR = 100.0  # chattering: total variation rate above 100 x the A-optimal perfect tracker's


def floor_tv_rate(ctx: Context, run_id: str) -> float:
    """Total variation per second of the A-optimal perfect tracker's torque over the error window [N m/s]."""
    fl = ctx.floor(run_id)
    t = fl.index.to_numpy(float)
    tau = group(fl, "tau")[in_window(t)]
    return float(np.linalg.norm(np.diff(tau, axis=0), axis=1).sum() / (WINDOW[1] - WINDOW[0]))


def convergence_rows(df: pd.DataFrame, tv_floor: float) -> list[dict]:
    """Per controller: value at the finest step, change from the next step, converged?, chatter/diverge onset."""
    rows = []
    for lab in _labels(df):
        sub = df[df["label"] == lab].sort_values("simulation.dt")
        ok = sub[sub["status"] == "ok"]
        row: dict = {"controller": lab, "finest dt [s]": float(ok["simulation.dt"].iloc[0]) if len(ok) else math.nan}
        for m, name in CONV_METRICS.items():
            if len(ok) >= 2:
                a, b = float(ok[m].iloc[0]), float(ok[m].iloc[1])
                rel = abs(b - a) / abs(a) if a else math.nan
                row[f"{name} at finest dt"] = a
                row[f"{name}: change from next dt"] = rel
            else:
                row[f"{name} at finest dt"] = float(ok[m].iloc[0]) if len(ok) else math.nan
                row[f"{name}: change from next dt"] = math.nan
        conv = [name for name in CONV_METRICS.values() if row[f"{name}: change from next dt"] < CONVERGED]
        row["converged (< 1% change)"] = ", ".join(conv) if conv else "none"
        chat = ok[ok["metrics.chattering_index"] > CHATTER_FACTOR * tv_floor]["simulation.dt"]
        smooth = ok[ok["metrics.chattering_index"] <= CHATTER_FACTOR * tv_floor]["simulation.dt"]
        if not len(chat):
            row["chatters at"] = "no step"
        elif not len(smooth):
            row["chatters at"] = "every step"
        else:
            row["chatters at"] = f"dt >= {chat.min():g} s" if chat.min() > smooth.max() else \
                ", ".join(f"{x:g}" for x in chat)
        bad = sub[sub["status"] != "ok"]
        row["diverges at"] = "; ".join(f"dt = {r['simulation.dt']:g}: {status_text(r)}"
                                       for _, r in bad.iterrows()) or "no step"
        rows.append(row)
    return rows


def stepsize_section(ctx: Context) -> list[Block]:
    """What has converged in the step, and where each controller chatters or diverges; the figures against dt
    are generated from the study (``studies``)."""
    df = ctx.study("step_size")
    if not len(df):
        return []
    ref = df[df["status"] == "ok"]
    tv = floor_tv_rate(ctx, ref["run_id"].iloc[0]) if len(ref) else math.nan
    rows = convergence_rows(df, tv)
    cols = list(rows[0]) if rows else ["controller"]
    table = Table(cols, rows, "Convergence in the step: the finest step against the next one; chattering and "
                  "divergence onset", key="step_convergence",
                  formats={c: fmt_pct for c in cols if c.endswith("change from next dt")})
    lead = Para(f"'Chatters' means a chattering index (total variation of v per second over {EW}) above "
                f"{CHATTER_FACTOR:g} x that of the perfect tracker's torque ({tv:.3g} N m/s). A metric has converged "
                f"when it changes by less than {CONVERGED:.0%} between the two finest steps. In the figure against "
                "simulation.dt below, a cross on the axis marks a step at which a controller diverged.")
    return [lead, table]
