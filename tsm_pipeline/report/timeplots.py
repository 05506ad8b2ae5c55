"""Time-series figures of one or more runs (the paper's Figs 2-11 and the variant comparisons)."""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from .catalog import FLOOR_COLOR, HORIZON, JOINT_COLORS, WINDOW, controller_color
from .data import group
from .runs import Context
from .style import TALL, note

# Kinds of time plot: y label(s) per panel.
KINDS = {
    "ee": ["$e^e_1$ [m]", "$e^e_2$ [m]"],
    "ea": ["$e^a$ [1/rad]"],
    "vnorm": ["$\\|v\\|$ [N m]"],
    "ehat": ["task-error norm [m]"],
    "qd": ["$\\dot q_i$ [rad/s]"],
    "eenorm": ["$\\|e^e\\|$ [m]"],
}
# The recorded series each kind draws (only these are read and handed to the drawing process).
SERIES_OF = {"ee": ("e",), "ea": ("e",), "eenorm": ("e",), "vnorm": ("v", "v_peak", "cum"), "ehat": ("e", "e_hat"),
             "qd": ("qd",)}


def _clip(ts: pd.DataFrame, window: tuple[float, float]) -> pd.DataFrame:
    t = ts.index.to_numpy(float)
    return ts[(t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)]


def _draw(ax_list, kind: str, label: str, ts: pd.DataFrame, color: str, full: bool, floor: pd.DataFrame | None,
          extra: pd.DataFrame | None = None):
    t = ts.index.to_numpy(float)
    if kind == "ee":
        e = group(ts, "e")
        for i, ax in enumerate(ax_list):
            ax.plot(t, e[:, i], color=color, label=label)
    elif kind == "ea":
        ax_list[0].plot(t, group(ts, "e")[:, 2], color=color, label=label)
    elif kind == "eenorm":
        ax_list[0].semilogy(t, np.linalg.norm(group(ts, "e")[:, :2], axis=1), color=color, label=label)
    elif kind == "vnorm":
        ax = ax_list[0]
        cum = group(ts, "cum")
        if cum.shape[1] and len(t) > 1:
            # mean ||v|| over each recording interval, exact from the running integral int ||v|| dt
            mean = np.diff(cum[:, 0]) / np.diff(t)
            tm = t[1:]
            ax.plot(tm, mean, color=color, label=f"{label}: mean $\\|v\\|$ per 1 ms")
            if "v_peak" in ts.columns:
                ax.fill_between(tm, mean, ts["v_peak"].to_numpy(float)[1:], color=color, alpha=0.2, lw=0,
                                label=f"{label}: up to max $\\|v\\|$ per 1 ms")
        else:
            ax.plot(t, np.linalg.norm(group(ts, "v"), axis=1), color=color, label=f"{label}: $\\|v\\|$ sampled")
    elif kind == "ehat":
        ax = ax_list[0]
        ax.semilogy(t, np.linalg.norm(group(ts, "e_hat"), axis=1), color=color,
                    label=f"{label}: $\\|\\hat e\\|$ (controller's estimate $z_0$)")
        ax.semilogy(t, np.linalg.norm(group(ts, "e"), axis=1), color=color, ls="--", lw=1.0,
                    label=f"{label}: true $\\|e\\|$")
        if extra is not None:
            te = extra.index.to_numpy(float)
            ax.semilogy(te, np.linalg.norm(group(extra, "e"), axis=1), color="0.5", ls=":", lw=1.0,
                        label="true $\\|e\\|$ without noise (experiment 2)")
    elif kind == "qd":
        qd = group(ts, "qd")
        for i in range(qd.shape[1]):
            ax_list[0].plot(t, qd[:, i], color=JOINT_COLORS[i % 3], label=f"$\\dot q_{i + 1}$")
    if kind == "vnorm" and floor is not None and len(floor):
        tf = floor.index.to_numpy(float)
        ax_list[0].plot(tf, np.linalg.norm(group(floor, "tau"), axis=1), color=FLOOR_COLOR, ls="--", lw=1.0,
                        label="A-optimal perfect tracker $\\|\\tau^*\\|$")


def draw_time(kind: str, runs: Sequence[tuple[str, str, pd.DataFrame]], window: tuple[float, float], title: str,
              floor: pd.DataFrame | None = None, extra: pd.DataFrame | None = None):
    """The figure of ``kind`` for ``runs`` = [(label, colour, time series clipped to ``window``)]."""
    full = window != WINDOW
    n_panels = len(KINDS[kind])
    fig, axes = plt.subplots(n_panels, 1, sharex=True, figsize=TALL if n_panels > 1 else None, squeeze=False)
    ax_list = list(axes[:, 0])
    for i, (label, color, ts) in enumerate(runs):
        # the floor and the reference run are the same for every run of a figure: draw them once
        _draw(ax_list, kind, label, ts, color, full, floor if i == 0 else None, extra if i == 0 else None)
    for ax, ylabel in zip(ax_list, KINDS[kind], strict=True):
        ax.set_ylabel(ylabel)
        ax.set_xlim(*window)
    if kind == "vnorm" and full:
        ax_list[0].set_yscale("log")
        note(ax_list[0], "log scale: the reaching phase")
    ax_list[-1].set_xlabel("t [s]")
    who = " and ".join(label for label, _, _ in runs)
    ax_list[0].set_title(f"{title}, {who}, t in [{window[0]:g}, {window[1]:g}] s")
    ax_list[0].legend(loc="best", ncol=1 if kind != "qd" else 3)
    return fig


def time_figure(ctx: Context, stem: str, kind: str, runs: Sequence[tuple[str, str]], title: str,
                windows: Sequence[tuple[float, float]] = (WINDOW, HORIZON), floor: bool = False,
                extra_run: str | None = None) -> list[str]:
    """One figure per window of ``kind`` for ``runs`` = [(label, run_id)]; returns the PNG names.

    The first window is the paper's [5, 9], the second the full horizon [0, 9] (its companion).
    """
    names = []
    for w, window in enumerate(windows):
        data = [(label, controller_color(label), _clip(ctx.ts(run_id, SERIES_OF[kind]), window))
                for label, run_id in runs]
        fl = _clip(ctx.floor(runs[0][1]), window) if floor else None
        ex = _clip(ctx.ts(extra_run, ("e",)), window) if extra_run else None
        names.append(ctx.figure(stem if w == 0 else f"{stem}_full", draw_time, kind, data, window, title, fl, ex))
    return names
