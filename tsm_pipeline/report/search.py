"""The section part of a study with a ``search:`` block (issue 23): how fast each optimiser finds the worst case,
the worst case found per controller beside its nominal run, and the claims ledger.

Everything is read from the store: the membership's replicate numbers say which optimiser, seed and evaluation
each run is (``pipeline.search``), the objective's value is recomputed from the stored metric
(``pipeline.robustness``), and the worst case's series are the stored ones.
"""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Sequence
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ..pipeline.robustness import NO_SCORE, WORST_SCORE, Objective
from ..pipeline.search import Search
from .catalog import TOL, TRACK_TOL, case_names, span
from .claims import bound_claim
from .doc import Block, Figure, Para, Table
from .runs import Context

RANDOM_COLOR, OPTIMIZER_COLOR = "#7f7f7f", "#1f77b4"


def evaluations(df: pd.DataFrame, search: Search) -> pd.DataFrame:
    """The study's evaluations (replicate > 0) with their optimizer, seed, evaluation number, value and score."""
    ev = df[df["replicate"] > 0].copy()
    decoded = [search.decode(int(r)) for r in ev["replicate"]]
    ev["optimizer"] = [d[0] for d in decoded]
    ev["seed"] = [d[1] for d in decoded]
    ev["evaluation"] = [d[2] for d in decoded]
    obj = search.objective
    metric = obj.column.removeprefix("metrics.")
    values = ev[obj.column] if obj.column in ev else pd.Series(math.nan, index=ev.index)
    ev["value"] = [obj.value({metric: v}, s) for v, s in zip(values, ev["status"], strict=True)]
    ev["score"] = [obj.score({metric: v}, s) for v, s in zip(values, ev["status"], strict=True)]
    return ev.sort_values(["case", "optimizer", "seed", "evaluation"], kind="stable")


def _back(obj: Objective, score: np.ndarray) -> np.ndarray:
    """The value of a best-so-far score (a metric maximised is scored by its negative; a diverged run, scored
    ``WORST_SCORE``, has rho = -inf, a run without a number NaN)."""
    score = np.asarray(score, float)
    value = -score if obj.sense == "max" else score.copy()
    value[score <= WORST_SCORE] = -math.inf if obj.falsifies else math.nan
    value[score >= NO_SCORE] = math.nan
    return value


def best_so_far(ev: pd.DataFrame, obj: Objective) -> dict[tuple[str, str], np.ndarray]:
    """(case, optimizer) -> (seeds, evaluations) array of the best value so far (NaN past a seed's stored end)."""
    out = {}
    for (case, opt), g in ev.groupby(["case", "optimizer"], sort=False):
        seeds = list(dict.fromkeys(g["seed"]))
        n = int(g["evaluation"].max()) + 1
        arr = np.full((len(seeds), n), np.nan)
        for i, seed in enumerate(seeds):
            s = g[g["seed"] == seed].sort_values("evaluation")
            arr[i, s["evaluation"].to_numpy(int)] = np.minimum.accumulate(s["score"].to_numpy(float))
        out[(case, opt)] = _back(obj, arr)
    return out


def _finite(x: float) -> str:
    return "-inf (diverged)" if x == -math.inf else f"{x:.4g}"


def draw_best_so_far(panels: Sequence[tuple[str, Sequence[tuple[str, str, np.ndarray]]]], ylabel: str,
                     title: str, bound: float | None):
    """A panel per case: per optimiser the median best-so-far over seeds against the evaluation number, with the
    band from the best to the worst seed; the bound (rho = 0) dotted."""
    n = len(panels)
    ncol = min(n, 3)
    nrow = math.ceil(n / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.6 * ncol, 2.6 * nrow + 0.6), squeeze=False)
    for ax, (name, lines) in zip(axes.ravel(), panels, strict=False):
        gone = [f"{label}: {int(np.isneginf(arr[:, -1]).sum())} of {arr.shape[0]} seeds diverge"
                for label, _, arr in lines if np.isneginf(arr[:, -1]).any()]
        for label, color, arr in lines:
            x = np.arange(1, arr.shape[1] + 1)
            with warnings.catch_warnings():  # a column of NaN (a seed not stored that far) is empty, not an error
                warnings.simplefilter("ignore", RuntimeWarning)
                med, lo, hi = np.nanmedian(arr, 0), np.nanmin(arr, 0), np.nanmax(arr, 0)
            ax.plot(x, med, color=color, label=f"{label} (median of {arr.shape[0]} seeds)")
            ax.fill_between(x, lo, hi, color=color, alpha=0.2, lw=0)
        if bound is not None:
            ax.axhline(0.0, ls=":", color="k", lw=1)
        ax.set_title("\n".join([name, *gone]), fontsize=9 if not gone else 7)
        ax.set_xlabel("evaluations")
        ax.set_ylabel(ylabel, fontsize=8)
        ax.ticklabel_format(axis="y", useOffset=False)
        ax.legend(fontsize=7)
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    fig.suptitle(title, fontsize=9)
    return fig


def draw_worst_series(rows: Sequence[tuple[str, dict[str, Any], dict[str, Any]]], window: Sequence[float],
                      tolerance: float, title: str):
    """A row per case: ||e^e||(t) (log) and ||v||(t) of its nominal run (grey) and of its worst case (colour)."""
    fig, axes = plt.subplots(len(rows), 2, figsize=(9.0, 1.9 * len(rows) + 0.7), squeeze=False)
    for (name, nominal, worst), (ax_e, ax_v) in zip(rows, axes, strict=True):
        for run, color, label in ((nominal, RANDOM_COLOR, "nominal"), (worst, OPTIMIZER_COLOR, "worst case found")):
            if not run:
                continue
            ax_e.semilogy(run["t"], np.maximum(run["ee"], 1e-12), color=color, lw=1, label=label)
            ax_v.semilogy(run["t"], np.maximum(run["v"], 1e-3), color=color, lw=0.8, label=label)
            if run.get("diverged") and len(run["t"]):  # it stops where the run left its limits
                for ax, y in ((ax_e, run["ee"]), (ax_v, run["v"])):
                    ax.plot(run["t"][-1], max(y[-1], 1e-12), "x", color=color, ms=8, mew=2)
                ax_e.annotate(f"diverged at t = {run['t'][-1]:.3g} s", (run["t"][-1], max(run["ee"][-1], 1e-12)),
                              xytext=(8, 4), textcoords="offset points", color=color, fontsize=7)
        ax_e.axhline(tolerance, ls=":", color="k", lw=1)
        ax_e.axvspan(window[0], window[1], color="k", alpha=0.06, lw=0)
        ax_e.set_ylabel(f"{name}\n||e^e|| [m]", fontsize=8)
        ax_v.set_ylabel("||v|| [N m]", fontsize=8)
    axes[0][0].legend(fontsize=7)
    axes[-1][0].set_xlabel("t [s]")
    axes[-1][1].set_xlabel("t [s]")
    fig.suptitle(title, fontsize=9)
    return fig


def _series(ctx: Context, row: pd.Series) -> dict[str, Any]:
    """t, ||e^e||, ||v|| of a stored run, and whether it diverged (its series stop where it did)."""
    ts = ctx.ts(row["run_id"], ("e", "v"))
    return {"t": ts.index.to_numpy(float), "ee": np.hypot(ts["e1"], ts["e2"]).to_numpy(float),
            "v": np.sqrt((ts[[c for c in ts.columns if re.fullmatch(r"v\d+", c)]] ** 2).sum(axis=1)).to_numpy(float),
            "diverged": row["status"] == "diverged"}


def _params(row: pd.Series, search: Search) -> str:
    """The searched values of a run, compact: X_hat = [0.55, 0.25, 0.4], d2 = 6.9, Y_hat = [...]."""
    parts = []
    for path in search.fields:
        cols = [c for c in row.index if c.startswith(path + "[")] or [path]  # a vector's elements, or the number
        vals = [row[c] for c in cols]
        short = path.rsplit(".", 1)[-1]
        parts.append(f"{short} = " + (f"{vals[0]:.4g}" if len(vals) == 1 else
                                      "[" + ", ".join(f"{v:.4g}" for v in vals) + "]"))
    return "; ".join(parts)


def _mc_evidence(ctx: Context, label: str, obj: Objective) -> str:
    """'held in k of n Monte Carlo runs of `benchmark` over its error window [5, 9] s' (rho >= 0 of the
    search's robustness value in a run), or '' (no Monte Carlo of ``label``, or an objective that is no claim)."""
    if not obj.falsifies:
        return ""
    found = []
    for name, spec in ctx.specs.items():
        if not (spec or {}).get("sample") or name not in set(ctx.runs["study"]):
            continue
        df = ctx.study(name)
        g = df[df["label"] == label]
        if not len(g) or obj.column not in g:
            continue
        metric = obj.column.removeprefix("metrics.")
        held = sum(obj.value({metric: v}, st) >= 0 for v, st in zip(g[obj.column], g["status"], strict=True))
        window = span((g["evaluation.error_window[0]"].iloc[0], g["evaluation.error_window[1]"].iloc[0]))
        found.append(f"held in {held} of n = {len(g)} Monte Carlo runs of `{name}` (all its scenarios, over "
                     f"{window} s)")
    return "; ".join(found)


def search_blocks(ctx: Context, name: str, df: pd.DataFrame) -> list[Block]:
    """The search part of the section of a study with a ``search:`` block (empty without one)."""
    spec = ctx.specs.get(name) or {}
    if not spec.get("search") or not len(df):
        return []
    search = Search.model_validate(spec["search"])
    obj = search.objective
    ev = evaluations(df, search)
    if not len(ev):
        return [Para("**Search**: no evaluation of the search is in the store yet (`tsm run` runs it).")]
    names = case_names(df)
    cases = [c for c in dict.fromkeys(df["case"])]
    nominal = df[df["replicate"] == 0].drop_duplicates("case").set_index("case")
    window = span((df["evaluation.error_window[0]"].iloc[0], df["evaluation.error_window[1]"].iloc[0]))
    horizon = f"{df['simulation.t_final'].iloc[0]:g}"
    what = obj.text()
    total = len(search.slots) * len(cases) * search.budget
    blocks: list[Block] = [Para(
        f"**Falsification search** over {', '.join(f'`{p}`' for p in search.fields)} "
        f"({', '.join(search.optimizers)}; {search.budget} evaluations per seed, seeds {search.seeds}, generations of "
        f"{search.population}; {len(ev)} of its {total} evaluations in the store; horizon {horizon} s, errors over "
        f"{window} s). The objective is {what}"
        + (": rho >= 0 keeps the claim, rho < 0 falsifies it; a run that diverges falsifies it (rho = -inf)."
           if obj.falsifies else f", the search looks for its {obj.sense}imum.")
        + " Every evaluation is an ordinary stored run (`tsm ls --study " + name + "`); `tsm run SPEC --case worst` "
        "replays the worst one and checks it bit for bit.")]
    curves = best_so_far(ev, obj)
    ylabel = (obj.robustness or obj.column.removeprefix("metrics.")) + f" [{obj.unit}]"
    panels = [(names[c], [(opt, OPTIMIZER_COLOR if opt != "random" else RANDOM_COLOR, curves[(c, opt)])
                          for opt in search.optimizers if (c, opt) in curves]) for c in cases]
    png = ctx.figure(f"study_{name}_best_so_far", draw_best_so_far, panels, ylabel,
                     f"{name}: the best {obj.robustness or obj.metric} found so far", obj.bound if obj.falsifies
                     else None)
    blocks.append(Figure([png], f"**{name}**: per controller, the best (lowest) value of {what} found so far "
                                "against the number of evaluations, for each optimiser: the median over its seeds, "
                                "and the band from its best to its worst seed. The dotted line is rho = 0. A diverged "
                                "run has rho = -inf, off the axis: a panel's title counts the seeds whose best is one.",
                         key=f"study_{name}_best_so_far"))
    blocks.append(_comparison(ev, search, names, cases, key=f"search_compare_{name}"))
    worst = {c: ev[ev["case"] == c].sort_values(["score", "optimizer", "seed", "evaluation"], kind="stable").iloc[0]
             for c in cases if (ev["case"] == c).any()}
    blocks.append(_worst_table(worst, nominal, search, names, key=f"search_worst_{name}"))
    rows = [(names[c], _series(ctx, nominal.loc[c]) if c in nominal.index else {}, _series(ctx, w))
            for c, w in worst.items()]
    png = ctx.figure(f"study_{name}_worst_series", draw_worst_series, rows,
                     (df["evaluation.error_window[0]"].iloc[0], df["evaluation.error_window[1]"].iloc[0]), TRACK_TOL,
                     f"{name}: the worst case found (blue) beside the nominal run (grey)")
    blocks.append(Figure([png], f"**{name}**: per controller, ||e^e||(t) (left, log; the dotted line is the "
                                f"tolerance {TOL} m, the shaded band the window {window} s) and ||v||(t) (right, log) "
                                "of the worst case found and of the nominal run; a run that diverges ends in a cross.",
                         key=f"study_{name}_worst_series"))
    blocks.append(_ledger(ctx, worst, nominal, ev, search, names, key=f"search_ledger_{name}"))
    return blocks


def _comparison(ev: pd.DataFrame, search: Search, names: dict[str, str], cases: list[str], key: str) -> Table:
    """Per controller and optimiser: the final best over the seeds (median, range), and the paired count of seeds on
    which the optimiser ended lower than random search."""
    obj = search.objective
    rows = []
    for c in cases:
        finals = {}
        for opt in search.optimizers:
            g = ev[(ev["case"] == c) & (ev["optimizer"] == opt)]
            finals[opt] = g.groupby("seed")["score"].min()
        for opt in search.optimizers:
            f = finals[opt]
            if not len(f):
                continue
            vals = _back(obj, f.to_numpy(float))
            row = {"controller": names[c], "optimizer": opt, "seeds": len(f),
                   "final best, median": _finite(float(np.median(vals))),
                   "range over seeds": f"[{_finite(float(vals.min()))}, {_finite(float(vals.max()))}]"}
            if opt != "random" and "random" in finals:
                both = f.index.intersection(finals["random"].index)
                wins = int((f[both] < finals["random"][both]).sum())
                ties = int((f[both] == finals["random"][both]).sum())
                row["lower than random"] = f"{wins} of {len(both)} seeds" + (f" ({ties} equal)" if ties else "")
            else:
                row["lower than random"] = "-"
            if obj.falsifies:  # the falsification rate over the seeds, and the runs to the first rho < 0
                g = ev[(ev["case"] == c) & (ev["optimizer"] == opt)]
                first = g[g["value"] < 0].groupby("seed")["evaluation"].min() + 1
                row["falsified"] = f"{len(first)} of {len(f)} seeds"
                row["runs to the first rho < 0, per seed"] = ", ".join(str(int(first[k])) if k in first.index else "-"
                                                                       for k in f.index)
            rows.append(row)
    falsify = ["falsified", "runs to the first rho < 0, per seed"] if obj.falsifies else []
    return Table(["controller", "optimizer", "seeds", "final best, median", "range over seeds", "lower than random",
                  *falsify], rows,
                 f"The best {obj.robustness or obj.metric} each optimiser found in its {search.budget} evaluations, "
                 "over its seeds; 'lower than random' pairs the seeds (the issue's acceptance: lower on at least 8 of "
                 "10 seeds)" + ("; the seeds on which it found a run with rho < 0, and at which evaluation of each "
                                "(the number of simulations to the first failure)." if obj.falsifies else "."),
                 key=key)


def _worst_table(worst: dict[str, pd.Series], nominal: pd.DataFrame, search: Search, names: dict[str, str],
                 key: str) -> Table:
    obj = search.objective
    metric = obj.column.removeprefix("metrics.")
    rows = []
    for c, w in worst.items():
        nom = nominal.loc[c] if c in nominal.index else None
        rows.append({"controller": names[c], "value": _finite(float(w["value"])),
                     "nominal": _finite(obj.value({metric: nom[obj.column]}, nom["status"])) if nom is not None
                     else "-", "found by": f"{w['optimizer']}, seed {w['seed']}, evaluation {int(w['evaluation']) + 1}",
                     "max |e^e| [m]": f"{w['metrics.max_abs_ee']:.3g}",
                     "peak ||v|| [N m]": f"{w['metrics.peak_torque']:.4g}",
                     "parameters": _params(w, search), "run": f"`{w['run_id']}`"})
    return Table(["controller", "value", "nominal", "found by", "max |e^e| [m]", "peak ||v|| [N m]", "parameters",
                  "run"], rows, f"The worst case found per controller: its {obj.text()} ('value'), the same for the "
                            "nominal run, where it was found, its metrics and its searched values.", key=key)


def _claim_text(obj: Objective) -> str:
    """The ledger's claim: the row of ``report.claims`` whose bound the objective's robustness value measures
    ("Both (3.29)-(3.30) and (4.5) track ... (Sec. 4, ...): per run, rho_track >= 0 over the admissible set")."""
    if not obj.falsifies:
        return f"the {obj.sense} of {obj.column}"
    per_run = f"{obj.text().split(' = ')[0]} >= 0 over the admissible set"
    c = bound_claim(obj.robustness)
    return per_run if c is None else f"{c.text} ({c.source}): per run, {per_run}"


def _ledger(ctx: Context, worst: dict[str, pd.Series], nominal: pd.DataFrame, ev: pd.DataFrame, search: Search,
            names: dict[str, str], key: str) -> Table:
    """The claims ledger: the Monte Carlo's evidence, then what the search found."""
    obj = search.objective
    rows = []
    label = ev.drop_duplicates("case").set_index("case")["label"]
    claim = _claim_text(obj)
    for c, w in worst.items():
        n = int((ev["case"] == c).sum())
        shape = (f"n = {n} evaluations ({' and '.join(search.optimizers)}, {search.budget} each on "
                 f"{len(search.seeds)} seeds)")
        mc = _mc_evidence(ctx, label[c], obj) or "no Monte Carlo in the store"
        if obj.falsifies and w["value"] < 0:
            nom = nominal.loc[c] if c in nominal.index else None
            first = ev[(ev["case"] == c) & (ev["value"] < 0)].sort_values("evaluation").iloc[0]
            rho = "-inf: the run diverges" if w["value"] == -math.inf else f"{w['value']:.4g} {obj.unit}"
            found = (f"falsified by search at {_params(w, search)} (rho = {rho}; "
                     f"the first rho < 0 at evaluation {int(first['evaluation']) + 1} of {first['optimizer']}, "
                     f"seed {first['seed']})")
            if nom is not None and obj.value({obj.column.removeprefix('metrics.'): nom[obj.column]}, nom["status"]) < 0:
                found += "; its nominal run falsifies it already"
        elif obj.falsifies:
            found = f"not falsified in {shape} (least rho = {_finite(float(w['value']))} {obj.unit})"
        else:
            found = f"worst {obj.column} = {_finite(float(w['value']))} {obj.unit} in {shape}"
        rows.append({"controller": names[c], "claim": claim, "Monte Carlo": mc, "search": found})
    return Table(["controller", "claim", "Monte Carlo", "search"], rows,
                 "The claims ledger: what the Monte Carlo of the same controller held (its own horizon and window), "
                 "and whether the search falsified the claim.", key=key)


__all__ = ["search_blocks", "evaluations", "best_so_far"]
