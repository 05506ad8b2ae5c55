"""Ablations: with and without A, the boundary-layer epsilon, the measurement-noise level."""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from .catalog import C45, C329, EW, FLOOR_COLOR, TW, controller_color, in_window, label_order
from .data import group
from .doc import Block, Bullets, Figure, Para, Table
from .runs import Context
from .style import note

METRIC_LABELS = {
    "metrics.torque_norm_l2": "torque norm, L2 [N m s$^{1/2}$]",
    "metrics.torque_norm_integral": "torque norm, integral [N m s]",
    "metrics.max_abs_ee": f"max $|e^e|$ over {EW} [m]",
    "metrics.max_abs_ea": f"max $|e^a|$ over {EW} [1/rad]",
    "metrics.mean_A": f"mean of $A$ over {EW}",
    "metrics.chattering_index": "chattering index [N m/s]",
}


def loglog_slope(x: np.ndarray, y: np.ndarray) -> float:
    """Least-squares slope of log y against log x over the positive, finite points (nan if < 2)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = (x > 0) & (y > 0) & np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 2 or np.unique(x[ok]).size < 2:
        return math.nan
    return float(np.polyfit(np.log10(x[ok]), np.log10(y[ok]), 1)[0])


def _labels(df: pd.DataFrame) -> list[str]:
    return sorted(set(df["label"]), key=lambda s: (label_order(s), s))


def _floor_lines(ax, df: pd.DataFrame, metric: str) -> None:
    col = {"metrics.torque_norm_l2": "metrics.floor_torque_norm_l2",
           "metrics.torque_norm_integral": "metrics.floor_torque_norm_integral"}.get(metric)
    reading = "L2" if metric == "metrics.torque_norm_l2" else "integral"
    if col and col in df and df[col].notna().any():
        ax.axhline(float(df[col].dropna().iloc[0]), color=FLOOR_COLOR, ls="--", lw=1.0,
                   label=f"A-optimal perfect tracker ({reading})")


def _failed_note(df: pd.DataFrame) -> str:
    bad = df[df["status"] != "ok"]
    return "" if not len(bad) else f" {len(bad)} run(s) did not complete and are not plotted (see the table)."


# --- with and without A ----------------------------------------------------------------------


OBJECTIVE_METRICS = ["metrics.torque_norm_l2", "metrics.max_abs_ea", "metrics.max_abs_ee", "metrics.mean_A"]


def draw_objective(ok: pd.DataFrame):
    """2 x 2: the objective ablation's metrics against ||X_hat - X||, with A solid, without A dashed."""
    fig, axes = plt.subplots(2, 2, figsize=(8.0, 5.6))
    for ax, m in zip(axes.ravel(), OBJECTIVE_METRICS, strict=True):
        for lab in _labels(ok):
            g = ok[ok["label"] == lab].groupby("x_hat_error")[m].median()
            with_a = bool(ok[ok["label"] == lab]["controller.objective"].iloc[0])
            c = controller_color(lab)
            ax.plot(g.index, g.to_numpy(), "o-" if with_a else "s--", color=c, mfc=c if with_a else "white",
                    label=f"{lab} ({'with' if with_a else 'without'} A)")
        if m != "metrics.mean_A":
            ax.set_yscale("log")
        if m == "metrics.torque_norm_l2":
            _floor_lines(ax, ok, m)
        ax.set_xlabel("$\\|\\hat X - X\\|_2$ [m]")
        ax.set_ylabel(METRIC_LABELS[m])
    axes[0, 0].legend()
    fig.suptitle("With (solid) and without (dashed) the objective A, against the error of X_hat")
    return fig


def objective_section(ctx: Context) -> list[Block]:
    df = ctx.study("ablation_objective")
    ok = df[df["status"] == "ok"]
    metrics = OBJECTIVE_METRICS
    columns = ["label", "x_hat_error", "controller.objective", *metrics, "metrics.floor_torque_norm_l2"]
    png = ctx.figure("ablation_objective", draw_objective, ok[columns].reset_index(drop=True))
    rows = []
    for (_, xe, lab), g in ok.groupby(["controller.switching", "x_hat_error", "label"], sort=True):
        rows.append({"switching": str(g["controller.switching"].iloc[0]).replace("_", " "),
                     "||X_hat - X|| [m]": float(xe),
                     "A": "with" if bool(g["controller.objective"].iloc[0]) else "without", "controller": lab,
                     **{METRIC_LABELS[m].replace("$", ""): float(g[m].median()) for m in
                        ["metrics.torque_norm_integral", *metrics]}})
    table = Table(list(rows[0]) if rows else ["||X_hat - X|| [m]"], rows,
                  "With and without A (median over the runs of each point)", key="ablation_objective")
    return [Figure([png], f"Torque norm, max |e^a|, max |e^e| and the mean of A over {EW} against the error of the "
                          "estimated link lengths X_hat, for each controller with A and without it (legend)."
                   + _failed_note(df), key="ablation_objective"), Bullets(objective_findings(ok)), table]


def objective_findings(ok: pd.DataFrame) -> list[str]:
    """With against without A, per switching law: torque, e^a, mean A, from the stored metrics."""
    out = []
    for switching, g in ok.groupby("controller.switching"):
        w, wo = g[g["controller.objective"].astype(bool)], g[~g["controller.objective"].astype(bool)]
        if not len(w) or not len(wo):
            continue
        pw = w.groupby("x_hat_error")["metrics.torque_norm_l2"].median()
        pwo = wo.groupby("x_hat_error")["metrics.torque_norm_l2"].median()
        common = pw.index.intersection(pwo.index)
        lower = int((pw[common] < pwo[common]).sum())
        gain = ((pwo[common] - pw[common]) / pwo[common]).to_numpy()
        names = f"{', '.join(sorted(set(w['label'])))} against {', '.join(sorted(set(wo['label'])))}"
        out.append(
            f"**{switching.replace('_', ' ')}** ({names}): the torque norm (L2) is lower with A at {lower} of "
            f"{len(common)} X_hat errors, by {gain.min():.1%} to {gain.max():.1%}; max |e^a| is at most "
            f"{w['metrics.max_abs_ea'].max():.3g} with A and at least {wo['metrics.max_abs_ea'].min():.3g} without; "
            f"the mean of A is {w['metrics.mean_A'].mean():.4g} with A and {wo['metrics.mean_A'].min():.4g}.."
            f"{wo['metrics.mean_A'].max():.4g} without.")
    return out or ["No complete pair of runs with and without A."]


# --- epsilon ---------------------------------------------------------------------------------


def epsilon_section(ctx: Context) -> list[Block]:
    """Remark 5's slopes and the findings; the figures against epsilon are generated (``studies``)."""
    df = ctx.study("ablation_epsilon")
    ok = df[(df["status"] == "ok") & df["controller.epsilon"].notna()]
    rows = []
    for lab in _labels(ok):
        g = ok[ok["label"] == lab].groupby("controller.epsilon").median(numeric_only=True)
        eps, ee = g.index.to_numpy(float), g["metrics.max_abs_ee"].to_numpy()
        local = [loglog_slope(eps[i:i + 2], ee[i:i + 2]) for i in range(len(eps) - 1)]
        rows.append({"controller": lab, "epsilon range": f"{eps.min():g} .. {eps.max():g}",
                     "decades": float(np.log10(eps.max() / eps.min())) if eps.size else math.nan,
                     "fitted slope of max |e^e|": loglog_slope(eps, ee),
                     "local slopes (between neighbours)": ", ".join(f"{s:.2f}" for s in local)})
    table = Table(["controller", "epsilon range", "decades", "fitted slope of max |e^e|",
                   "local slopes (between neighbours)"], rows,
                  "Remark 5: the steady-state error against epsilon (log-log slopes)", key="epsilon_slopes")
    return [Para("Remark 5 predicts that the error shrinks with epsilon; the price is in chattering and torque. The "
                 f"figures below show the errors over {EW} s and the torque norms over {TW} s against epsilon."
                 + _failed_note(df)), Bullets(epsilon_findings(ok)), table]


def epsilon_findings(ok: pd.DataFrame) -> list[str]:
    """Where the error follows epsilon, where it saturates, and what chattering and torque do."""
    out = []
    for lab in _labels(ok):
        g = ok[ok["label"] == lab].groupby("controller.epsilon").median(numeric_only=True).sort_index()
        if len(g) < 2:
            continue
        eps, ee = g.index.to_numpy(float), g["metrics.max_abs_ee"].to_numpy(float)
        local = np.array([loglog_slope(eps[i:i + 2], ee[i:i + 2]) for i in range(len(eps) - 1)])
        shrinking = [f"{eps[i]:g}..{eps[i + 1]:g}" for i in range(len(local)) if local[i] > 0.5]
        flat = [f"{eps[i]:g}..{eps[i + 1]:g}" for i in range(len(local)) if local[i] <= 0.5]
        ci = g["metrics.chattering_index"].to_numpy(float)
        tl2 = g["metrics.torque_norm_l2"].to_numpy(float)
        text = (f"**{lab}**: max |e^e| goes from {ee[0]:.3g} m at epsilon = {eps[0]:g} to {ee[-1]:.3g} m at "
                f"{eps[-1]:g}; it shrinks with epsilon (local slope > 0.5) over {', '.join(shrinking) or 'no interval'}"
                f" and is flat or rising over {', '.join(flat) or 'no interval'}")
        text += (f". The chattering index spans {ci.min():.3g}..{ci.max():.3g} N m/s (largest at epsilon = "
                 f"{eps[int(np.argmax(ci))]:g}); the torque norm (L2) spans {tl2.min():.4g}..{tl2.max():.4g}")
        if "metrics.floor_torque_norm_l2" in g and np.isfinite(g["metrics.floor_torque_norm_l2"]).any():
            fl = float(g["metrics.floor_torque_norm_l2"].dropna().iloc[0])
            near = eps[tl2 < 1.05 * fl]
            within = ", ".join(f"{x:g}" for x in near)
            text += (f" against the A-optimal perfect tracker's {fl:.4g}"
                     + (f", within 5% of it at epsilon = {within}" if near.size else ""))
        out.append(text + ".")
    return out or ["Fewer than two complete epsilon values."]


# --- noise level -----------------------------------------------------------------------------


def _estimation_error(ctx: Context, run_id: str) -> float:
    """max over [5, 9] of ||e_hat^e - e^e||: how far the controller's task error is from the truth."""
    ts = ctx.ts(run_id, ("e", "e_hat"))
    t = ts.index.to_numpy(float)
    sel = in_window(t)
    e, eh = group(ts, "e")[sel, :2], group(ts, "e_hat")[sel, :2]
    return float(np.linalg.norm(eh - e, axis=1).max()) if e.size else math.nan


NOISE_PANELS = [("metrics.max_abs_ee", f"true max $|e^e|$ over {EW} [m]"),
                ("estimation_error", f"max $\\|\\hat e^e - e^e\\|$ over {EW} [m]"),
                ("metrics.torque_norm_l2", METRIC_LABELS["metrics.torque_norm_l2"])]
NOISE_NAMES = {"metrics.max_abs_ee": "true tracking error max |e^e|",
               "estimation_error": "error of the controller's task error, max ||e_hat^e - e^e||"}


def _by_level(ok: pd.DataFrame, lab: str, m: str):
    """(levels, median, min, max) of metric ``m`` of controller ``lab`` over the seeds of each noisy level."""
    g = ok[(ok["label"] == lab) & (ok["noise_level"] > 0)].groupby("noise_level")[m]
    return g.median().index.to_numpy(float), g.median().to_numpy(float), g.min().to_numpy(float), \
        g.max().to_numpy(float), g


def draw_noise(ok: pd.DataFrame):
    """1 x 3: errors and torque against the white-noise level, median over seeds and a min..max band."""
    fig, axes = plt.subplots(1, 3, figsize=(11.0, 3.9))
    for ax, (m, ylabel) in zip(axes, NOISE_PANELS, strict=True):
        for lab in _labels(ok):
            lvl, med, lo, hi, _ = _by_level(ok, lab, m)
            c = controller_color(lab)
            ax.fill_between(lvl, lo, hi, color=c, alpha=0.2, lw=0)
            slope = f", slope {loglog_slope(lvl, med):.2f}" if m != "metrics.torque_norm_l2" else ""
            ax.loglog(lvl, med, "o-", color=c, label=f"{lab}: median{slope}")
            clean = ok[(ok["label"] == lab) & (ok["noise_level"] == 0)][m]
            if len(clean):
                ax.axhline(float(clean.median()), color=c, ls=":", lw=1, label=f"{lab}: noise-free")
        if m != "metrics.torque_norm_l2" and len(ok):
            x = np.array(sorted(ok.loc[ok["noise_level"] > 0, "noise_level"].unique()))
            if x.size >= 2:
                y0 = float(ok[ok["noise_level"] == x[-1]][m].median())
                for order, ls in ((0.5, (0, (1, 2))), (1.0, (0, (4, 2)))):
                    ax.loglog(x, y0 * (x / x[-1]) ** order, color="0.45", ls=ls, lw=1,
                              label=f"O($\\rho^{{{order:g}}}$) reference")
        ax.set_xlabel("white-noise standard deviation $\\rho$ [rad, m]")
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=7)
    if not len(ok):
        note(axes[0], "no complete runs")
    fig.suptitle("Measurement-noise level: median over seeds, band = min..max")
    return fig


def noise_section(ctx: Context) -> list[Block]:
    df = ctx.study("ablation_noise")
    ok = df[df["status"] == "ok"].copy()
    ok["estimation_error"] = [_estimation_error(ctx, rid) for rid in ok["run_id"]]
    rows = []
    for m in NOISE_NAMES:
        for lab in _labels(ok):
            lvl, med, _, _, g = _by_level(ok, lab, m)
            rows.append({"controller": lab, "error": NOISE_NAMES[m], "levels": len(lvl),
                         "seeds per level": int(g.size().min()) if len(lvl) else 0,
                         "fitted slope": loglog_slope(lvl, med),
                         "slope, upper half of the levels": loglog_slope(lvl[len(lvl) // 2:], med[len(lvl) // 2:])})
    columns = ["label", "noise_level", "estimation_error", "metrics.max_abs_ee", "metrics.torque_norm_l2"]
    png = ctx.figure("ablation_noise", draw_noise, ok[columns].reset_index(drop=True))
    cols = ["controller", "error", "levels", "seeds per level", "fitted slope", "slope, upper half of the levels"]
    table = Table(cols,
                  rows, "Noise level: fitted log-log slopes (the paper: ||e_hat|| <= L_e O(rho) + O(gamma), "
                  "velocity estimates O(rho^(1/2)))", key="noise_slopes")
    text = ("The true tracking error and the error of the controller's own task-error signal against the "
            f"white-noise level, for {C329} and {C45}: median over seeds (line) and min..max (band), with "
            "O(rho^(1/2)) and O(rho) references through the largest level. The paper's orders are for the "
            "differentiators' estimates (Sec. 3, after (3.28)): positions O(rho), velocities O(rho^(1/2)); the paper's "
            "rho is normalised by L(t), which scales the x axis but not the slopes. At the smallest levels the error "
            "saturates at the noise-free error, which flattens the fitted slope: the slope over the upper half of the "
            "levels is also given."
            + _failed_note(df))
    findings = [f"**{r['controller']}**, {r['error']}: fitted slope {r['fitted slope']:.2f} over {r['levels']} levels "
                f"({r['slope, upper half of the levels']:.2f} over the upper half); the paper's orders are 1 for "
                "position estimates and 0.5 for velocity estimates." for r in rows]
    return [Figure([png], text, key="ablation_noise"), Bullets(findings or ["No complete runs."]), table]


__all__ = ["epsilon_section", "loglog_slope", "noise_section", "objective_section"]
