"""The "as printed" variants (docs/interpretation.md), each beside its default, with the consequence in one line."""

from __future__ import annotations

import math
import textwrap

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from .catalog import FLOOR_COLOR, HORIZON, HW, controller_color
from .data import group
from .doc import Block, Figure, Para, Table
from .runs import Context
from .tables import status_text

COMPARED = [("metrics.torque_norm_l2", "torque norm (L2)"), ("metrics.torque_norm_integral", "torque norm (integral)"),
            ("metrics.max_abs_ee", "max |e^e|"), ("metrics.max_abs_ea", "max |e^a|"),
            ("metrics.peak_torque", "peak ||v||"), ("metrics.mean_A", "mean A")]


def _option_distance(a: str, b: str) -> int:
    sa, sb = set(filter(None, a.split("; "))), set(filter(None, b.split("; ")))
    return len(sa ^ sb)


def default_of(ctx: Context, row: pd.Series) -> pd.Series | None:
    """The closest run of the same controller (by the paper's equation numbers: the label adds the switch) with
    every as-printed switch at its default: same study first, then the whole store."""
    for pool in (ctx.study(row["study"]), ctx.runs):
        cand = pool[(pool["variant"] == "") & (pool["family"] == row["family"])
                    & pool["status"].isin(["ok", "diverged"])]
        if len(cand):
            dist = cand["options"].map(lambda o: _option_distance(o, row["options"]))
            return cand.loc[dist.idxmin()]
    return None


def _min_abs_det(ctx: Context, run_id: str) -> float:
    try:
        return float(np.abs(ctx.diag(run_id)["det_J"].to_numpy(float)).min())
    except Exception:  # no diagnostics stored or recomputable
        return math.nan


def consequence(ctx: Context, var: pd.Series, base: pd.Series | None) -> str:
    """One line: what the switch does to the run."""
    if var["status"] != "ok":
        return status_text(var)
    if base is None:
        return "completes; no default run to compare with"
    parts = []
    for col, name in COMPARED:
        a, b = float(var[col]), float(base[col])
        if math.isfinite(a) and math.isfinite(b) and b and (a / b > 1.25 or a / b < 0.8):
            parts.append(f"{name} {a:.3g} vs {b:.3g} (x{a / b:.3g})")
    da, db = _min_abs_det(ctx, var["run_id"]), _min_abs_det(ctx, base["run_id"])
    if math.isfinite(da) and math.isfinite(db) and da < 0.2 * db:
        parts.append(f"min |det J| {da:.2g} vs {db:.2g} (near-singular extended Jacobian)")
    return "completes; " + ("; ".join(parts) if parts else "within 25% of the default on every metric")


def draw_variants(pairs: list[tuple[dict, dict | None]]):
    """A row per variant: ||e^e||, |e^a| and max ||v|| per sample of the variant (dashed black) and its default.

    Each side is a dict with label, family (the label without the switch), variant, status, t_stop and its time
    series ``ts`` (None: no default run).
    """
    n = len(pairs)
    fig, axes = plt.subplots(n, 3, figsize=(12.0, 2.3 * n + 0.6), squeeze=False, sharex=True)
    for (var, base), (ax_e, ax_a, ax_v) in zip(pairs, axes, strict=True):
        for row, style in ((base, "-"), (var, "--")):
            if row is None or row["ts"] is None:
                continue
            ts = row["ts"]
            t = ts.index.to_numpy(float)
            is_var = row is var
            c = FLOOR_COLOR if is_var else controller_color(row["label"])
            name = "as printed" if is_var else "default"
            ax_e.semilogy(t, np.linalg.norm(group(ts, "e")[:, :2], axis=1), style, color=c, lw=1, label=name)
            ax_a.semilogy(t, np.abs(group(ts, "e")[:, 2]), style, color=c, lw=1, label=name)
            ax_v.semilogy(t, np.maximum(ts["v_peak"].to_numpy(float), 1e-3), style, color=c, lw=1, label=name)
            if row["status"] == "diverged":
                for ax in (ax_e, ax_a, ax_v):
                    ax.axvline(float(row["t_stop"]), color=c, ls=":", lw=1)
                ax_e.annotate(f"diverged at t = {float(row['t_stop']):.3g} s", (float(row["t_stop"]), 0.5),
                              xycoords=("data", "axes fraction"), xytext=(6, 0), textcoords="offset points",
                              fontsize=8)
        ax_e.set_ylabel("$\\|e^e\\|$ [m]")
        ax_a.set_ylabel("$|e^a|$ [1/rad]")
        ax_v.set_ylabel("max $\\|v\\|$ per 1 ms [N m]")
        ax_a.set_title(textwrap.fill(f"{var['family']}: {var['variant']}", 70), fontsize=9)
        ax_e.legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
        ax.set_xlim(*HORIZON)
    fig.suptitle(f"'As printed' variants (dashed black) against the default (colour), t in {HW} s")
    return fig


def _side(ctx: Context, row: pd.Series | None) -> dict | None:
    """What the variants figure needs of one run: label, variant, status, t_stop and its time series."""
    if row is None:
        return None
    done = row["status"] in ("ok", "diverged")
    return {"label": row["label"], "family": row["family"], "variant": row["variant"], "status": row["status"],
            "t_stop": row["t_stop"],
            "ts": ctx.ts(row["run_id"], ("e", "v_peak")) if done else None}


def variants_figure(ctx: Context, pairs: list[tuple[pd.Series, pd.Series | None]]) -> str:
    return ctx.figure("as_printed", draw_variants, [(_side(ctx, var), _side(ctx, base)) for var, base in pairs])


def asprinted_section(ctx: Context) -> list[Block]:
    df = ctx.study("as_printed")
    variants = df[df["variant"] != ""]
    if not len(variants):
        return [Para("The study holds no run with an as-printed switch set.")]
    pairs, rows = [], []
    for _, var in variants.iterrows():
        base = default_of(ctx, var)
        pairs.append((var, base))
        row = {"controller": var["family"], "as-printed switch": var["variant"], "case": var["case"],
               "default case": "-" if base is None else f"{base['case']} ({base['study']})",
               "consequence": consequence(ctx, var, base)}
        for col, name in COMPARED[:4]:
            row[f"{name}: printed"] = float(var[col])
            row[f"{name}: default"] = math.nan if base is None else float(base[col])
        rows.append(row)
    table = Table(list(rows[0]), rows, "Each 'as printed' variant against our default", key="as_printed")
    png = variants_figure(ctx, pairs)
    return [table, Figure([png], "||e^e|| and the largest ||v|| per 1 ms sample of each variant (dashed black) and "
                                 "its default (colour); a diverged run ends where its line ends.", key="as_printed")]
