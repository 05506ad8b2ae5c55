"""Draw functions of the figures generated from a study's structure (pure: plain data in, a Figure out).

``studies`` prepares the data (means, intervals, time series) from the index and the store; these
functions only draw, so ``render`` can hash their inputs and run them in worker processes. A line is
a dict: ``label``, ``color``, ``dash``, ``marker`` (its case's look, ``catalog.case_styles``), ``x``
(numbers, or positions of categories), per metric ``mean``, ``low``, ``high`` (NaN where undefined)
and ``failed`` (x of the points with a run that did not complete).
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import LogNorm, Normalize

from .catalog import FLOOR_COLOR
from .style import WIDE, note

Line = dict  # see the module docstring


def _log_worthy(values: Sequence[np.ndarray]) -> bool:
    """True when every finite value is positive and they span more than two decades."""
    v = np.concatenate([np.asarray(a, float).ravel() for a in values]) if values else np.array([])
    v = v[np.isfinite(v)]
    return bool(v.size and v.min() > 0 and v.max() / v.min() > 100)


def _x_axis(ax, label: str, log: bool, categories: Sequence[str] | None) -> None:
    ax.set_xlabel(label)
    if categories is not None:
        ax.set_xticks(range(len(categories)), categories, rotation=20 if max(map(len, categories)) > 8 else 0,
                      fontsize=8)
        ax.set_xlim(-0.5, len(categories) - 0.5)
    elif log:
        ax.set_xscale("log")


def _plot_line(ax, line: Line, metric: str, joined: bool = True) -> None:
    x, mean = np.asarray(line["x"], float), np.asarray(line["mean"][metric], float)
    low, high = np.asarray(line["low"][metric], float), np.asarray(line["high"][metric], float)
    has = np.isfinite(low) & np.isfinite(high)
    ax.plot(x, mean, marker=line.get("marker", "o"), ls=line.get("dash", "-") if joined else "none",
            color=line["color"], ms=4, label=line["label"])
    if has.any():
        err = np.vstack([mean[has] - low[has], high[has] - mean[has]])
        ax.errorbar(x[has], mean[has], yerr=np.maximum(err, 0), fmt="none", ecolor=line["color"], capsize=3, lw=1)
    failed = np.asarray(line.get("failed", []), float)
    if failed.size:
        ax.plot(failed, np.full(failed.size, 0.03), "x", color=line["color"], ms=8, mew=2,
                transform=ax.get_xaxis_transform())


def _plot_floors(ax, lines: Sequence[Line], metric: str, joined: bool) -> None:
    """The perfect tracker's value of ``metric`` (dashed; a bar at each category of a categorical axis): one black
    line if all lines share it."""
    floors = [(line, np.asarray(line.get("floor", {}).get(metric, []), float)) for line in lines]
    floors = [(line, f) for line, f in floors if f.size and np.isfinite(f).any()]
    if not floors:
        return
    first = floors[0][1]
    shared = all(f.shape == first.shape and np.allclose(f, first, equal_nan=True) for _, f in floors)
    style = "--" if joined else "_"
    if shared and not joined:  # a bar at every category of every line, not under the first line's only
        ax.plot(np.concatenate([np.asarray(line["x"], float) for line, _ in floors]),
                np.concatenate([f for _, f in floors]), style, color=FLOOR_COLOR, ms=14,
                label="A-optimal perfect tracker")
        return
    for line, f in floors[:1] if shared else floors:
        ax.plot(line["x"], f, style, color=FLOOR_COLOR if shared else line["color"], lw=1, ms=14,
                label="A-optimal perfect tracker" if shared else f"A-optimal tracker, {line['label']}")


def draw_metric_lines(panels: Sequence[tuple[str, str, str]], lines: Sequence[Line], x_label: str, log_x: bool,
                      categories: Sequence[str] | None, title: str, log_y: dict | None = None):
    """One panel per (metric, panel title, y label): each line's mean with its 95 % interval as error bars.

    A line's ``floor`` (metric -> values at its x) is drawn dashed: once in black when every line has the
    same, else in the line's colour. ``log_y`` forces a panel's y scale (default: log when the values span
    more than two decades).
    """
    n = len(panels)
    cols = 2 if n > 1 else 1
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(8.6, 2.9 * rows + 0.6) if n > 1 else WIDE, squeeze=False)
    for ax, (metric, panel, ylabel) in zip(axes.ravel(), panels, strict=False):
        for j, line in enumerate(lines):  # categories are not joined; side by side, lines do not hide each other
            shift = 0.0 if categories is None else 0.08 * (j - (len(lines) - 1) / 2)
            _plot_line(ax, {**line, "x": np.asarray(line["x"], float) + shift,
                            "failed": np.asarray(line.get("failed", []), float) + shift}, metric, categories is None)
        _plot_floors(ax, lines, metric, categories is None)
        means = [line["mean"][metric] for line in lines]
        if (log_y or {}).get(metric, _log_worthy(means)):
            ax.set_yscale("log")
        if not any(np.isfinite(np.asarray(m, float)).any() for m in means):
            note(ax, "no completed run")
        _x_axis(ax, x_label, log_x, categories)
        ax.set_ylabel(_wrap([ylabel], fig.get_figheight() / rows - 1.0, 10))  # a long header fits its axis
        ax.set_title(textwrap.fill(panel, 60), fontsize=9)
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    handles, labels = axes.ravel()[0].get_legend_handles_labels()
    if handles:  # as many columns as the longest entry leaves room for (an entry is ~0.06 in a character, 8 pt)
        fits = int(fig.get_figwidth() / (0.06 * max(map(len, labels)) + 0.5))
        fig.legend(handles, labels, loc="outside lower center", ncol=max(1, min(3, len(handles), fits)), fontsize=8)
    fig.suptitle(title)
    return fig


def draw_heatmaps(maps: Sequence[tuple[str, dict[str, np.ndarray]]], panels: Sequence[tuple[str, str]],
                  x_label: str, x_ticks: Sequence[str], y_label: str, y_ticks: Sequence[str], title: str):
    """Heat maps, two to a row, of each metric of ``panels`` for each case: ``maps`` = [(case, {metric:
    (len(y_ticks), len(x_ticks)) means}, the number of runs of each cell that did not complete)]; each cell
    shows its value, an x below it where a run did not complete (the x alone where none did), '-' where
    there is no value and no failed run."""
    cells = [(case, values, np.asarray(bad), metric, label) for case, values, bad in maps for metric, label in panels]
    cols = min(2, len(cells))
    rows = math.ceil(len(cells) / cols)
    width = min(4.6, 1.2 + 0.75 * len(x_ticks))
    fig, axes = plt.subplots(rows, cols, figsize=(cols * width + 1.0, rows * (0.9 + 0.5 * len(y_ticks)) + 0.6),
                             squeeze=False)
    for k, (ax, (case, values, bad, metric, label)) in enumerate(zip(axes.ravel(), cells, strict=False)):
        z = np.asarray(values[metric], float)
        finite = z[np.isfinite(z)]
        lo, hi = (finite.min(), finite.max()) if finite.size else (0.0, 1.0)
        norm = LogNorm(lo, hi) if lo > 0 and hi / lo > 100 else Normalize(lo, hi)
        im = ax.imshow(np.ma.masked_invalid(z), origin="lower", aspect="auto", cmap="viridis", norm=norm)
        ax.set_facecolor("0.93")  # a cell without a value: light grey, its mark in black
        for (i, j), v in np.ndenumerate(z):
            finite = bool(np.isfinite(v))
            text = (f"{v:.3g}" if finite else "") + ("\nx" if finite and bad[i, j] else "x" if bad[i, j] else "")
            ax.text(j, i, text or "-", ha="center", va="center", fontsize=7.5,
                    color="white" if finite and float(norm(v)) <= 0.6 else "black")
        ax.set_xticks(range(len(x_ticks)), x_ticks, fontsize=7.5, rotation=30 if len(x_ticks) > 5 else 0)
        ax.set_yticks(range(len(y_ticks)), y_ticks, fontsize=7.5)
        ax.grid(False)
        ax.set_title(textwrap.fill(label + (f" (case {case})" if len(maps) > 1 else ""), 55), fontsize=8.5)
        ax.set_xlabel(x_label, fontsize=8)
        if k % cols == 0:  # the same y axis in every column: labelled once a row, not over the neighbour's colorbar
            ax.set_ylabel(_wrap([y_label], 0.8 + 0.5 * len(y_ticks), 8), fontsize=8)
        fig.colorbar(im, ax=ax, shrink=0.9)
    for ax in axes.ravel()[len(cells):]:
        ax.set_visible(False)
    fig.suptitle(title)
    return fig


def draw_overlays(runs: Sequence[dict], title: str):
    """||e^e|| and the mean ||v|| per recording interval against t, one line per run (dicts with label, color,
    style, t, ee, t_mid, v_mean)."""
    fig, (ax_e, ax_v) = plt.subplots(2, 1, sharex=True, figsize=(8.6, 5.6))
    for run in runs:
        ax_e.semilogy(run["t"], np.maximum(run["ee"], 1e-12), run["style"], color=run["color"], lw=1,
                      label=run["label"])
        ax_v.semilogy(run["t_mid"], np.maximum(run["v_mean"], 1e-6), run["style"], color=run["color"], lw=1)
    ax_e.set_ylabel("$\\|e^e\\|$ [m]")
    ax_v.set_ylabel("mean $\\|v\\|$ per interval [N m]")
    ax_v.set_xlabel("t [s]")
    fig.legend(*ax_e.get_legend_handles_labels(), loc="outside lower center", ncol=2 if len(runs) > 3 else 1,
               fontsize=7.5)
    fig.suptitle(title)
    return fig


def draw_scatter(groups: Sequence[dict], x_label: str, y_label: str, log_x: bool, log_y: bool, title: str,
                 categories: Sequence[str] | None = None):
    """Every completed run as a point, one colour per group (dicts with label, color, marker, x, y)."""
    fig, ax = plt.subplots(figsize=WIDE)
    for g in groups:
        ax.plot(g["x"], g["y"], g.get("marker", "o"), color=g["color"], ms=4, alpha=0.8, label=g["label"])
    _x_axis(ax, x_label, log_x, categories)
    if log_y:
        ax.set_yscale("log")
    ax.set_ylabel(y_label)
    if len(groups) > 1:
        ax.legend(fontsize=8)
    ax.set_title(title)
    return fig


def draw_box(groups: Sequence[tuple[str, np.ndarray, str]], x_label: str, y_label: str, log_y: bool, title: str):
    """A box per group (name, values, colour) of completed runs (median, quartiles, 1.5 IQR whiskers), every run as
    a dot in the group's colour."""
    fig, ax = plt.subplots(figsize=WIDE)
    data = [np.asarray(v, float)[np.isfinite(np.asarray(v, float))] for _, v, _ in groups]
    ax.boxplot(data, showfliers=False)
    for i, (v, (_, _, color)) in enumerate(zip(data, groups, strict=True), start=1):
        ax.plot(np.full(v.size, i) + np.linspace(-0.12, 0.12, v.size), v, "o", color=color, ms=3, alpha=0.8)
    ax.set_xticks(range(1, len(groups) + 1), [f"{name}\n(n = {d.size})" for (name, _, _), d in zip(groups, data,
                                                                                                      strict=True)],
                  fontsize=8)
    ax.set_xlabel(x_label)
    ax.set_ylabel(y_label)
    if log_y:
        ax.set_yscale("log")
    ax.set_title(title)
    return fig


def draw_series(runs: Sequence[dict], y_label: str, log_x: bool, log_y: bool, title: str):
    """A recorded series against t, one line per run (dicts with label, color, style, t, y)."""
    fig, ax = plt.subplots(figsize=WIDE)
    seen = set()
    for run in runs:
        label = run["label"] if run["label"] not in seen else None
        seen.add(run["label"])
        ax.plot(run["t"], run["y"], run["style"], color=run["color"], lw=1, label=label)
    if log_x:
        ax.set_xscale("log")
    if log_y:
        ax.set_yscale("log")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(y_label)
    ax.legend(fontsize=7, ncol=2 if len(seen) > 6 else 1)
    ax.set_title(title)
    return fig


def _wrap(pieces: Sequence[str], width_in: float, fontsize: float, sep: str = "   ") -> str:
    """``pieces`` joined by ``sep`` into lines of at most ``width_in`` inches at ``fontsize`` points (a character
    is about 0.55 em wide), breaking between pieces only (a long piece is wrapped alone)."""
    chars = max(20, int(width_in * 72 / (0.55 * fontsize)))
    lines: list[str] = []
    for piece in pieces:
        if lines and len(lines[-1]) + len(sep) + len(piece) <= chars:
            lines[-1] += sep + piece
        else:
            lines += textwrap.wrap(piece, chars) or [""]
    return "\n".join(lines)


def draw_mc_boxes(panels: Sequence[tuple[str, Sequence[Sequence[np.ndarray]]]], scenarios: Sequence[str],
                  labels: Sequence[str], colors: Sequence[str], title: str, tolerance: float = 1e-3,
                  hatches: Sequence[str | None] | None = None):
    """A grid of box plots: a row per (metric header, values[scenario][case]), a column per scenario, a box per
    case (median, quartiles, 1.5 IQR whiskers; its colour, hatched where its ``hatches`` entry is set) with every
    sample as a dot; log y where a row spans more than two decades; the tolerance dotted on the max |e^e| row.
    The title and the key of the numbered boxes are wrapped to the figure's width (one scenario is narrow)."""
    nrow, ncol = len(panels), len(scenarios)
    width = max(2.3 * ncol + 0.8, 5.0)
    hatches = list(hatches) if hatches is not None else [None] * len(labels)
    # tight layout from the start: fig.tight_layout() on a figure made under the report's constrained layout
    # swaps its layout engine and warns
    fig, axes = plt.subplots(nrow, ncol, figsize=(width, 2.2 * nrow + 0.9), squeeze=False, layout="tight")
    for r, (header, values) in enumerate(panels):
        log = _log_worthy([v for row in values for v in row])
        for c, scenario in enumerate(scenarios):
            ax = axes[r][c]
            data = [np.asarray(v, float)[np.isfinite(np.asarray(v, float))] for v in values[c]]
            pos = [i for i, d in enumerate(data, start=1) if d.size]
            if pos:
                parts = ax.boxplot([data[i - 1] for i in pos], positions=pos, showfliers=False, widths=0.6,
                                   patch_artist=True)
                for box, i in zip(parts["boxes"], pos, strict=True):
                    box.set(facecolor=colors[i - 1], alpha=0.35, edgecolor=colors[i - 1], hatch=hatches[i - 1])
            for i, d in enumerate(data, start=1):
                ax.plot(np.full(d.size, i) + np.linspace(-0.15, 0.15, d.size), d, "o", color=colors[i - 1], ms=2.5)
            if log:
                ax.set_yscale("log")
            if "e^e" in header:
                ax.axhline(tolerance, ls=":", color=FLOOR_COLOR, lw=1)
            ax.set_xticks(range(1, len(labels) + 1), [str(i) for i in range(1, len(labels) + 1)], fontsize=7)
            ax.set_xlim(0.4, len(labels) + 0.6)
            ax.tick_params(axis="y", labelsize=7)
            if r == 0:
                ax.set_title(scenario, fontsize=9)
            if c == 0:
                ax.set_ylabel("\n".join(textwrap.wrap(header, 22)), fontsize=8)
    key = [f"{i}: {lab}" for i, lab in enumerate(labels, start=1)]
    fig.suptitle(_wrap([title], width, 9) + "\n" + _wrap(key, width, 9), fontsize=9)
    return fig
