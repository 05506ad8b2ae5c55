"""Fair tuning of the baselines osc, jt_pd and (4.5) (issues 11, 22): the grid, the selection rule, the gains.

Each baseline's two main gains are chosen on a grid at the paper's nominal setting
(experiments/tuning_osc.yaml, experiments/tuning_jt_pd.yaml) by ``select_gains``: the smallest L2
torque norm over [1, 9] s among the runs that keep max |e^e| over [5, 9] s within the paper's
tolerance 1e-3 m, or, when none does, the best reachable error. The schema's defaults are the
selected gains; the section says whether they still are.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ..config.fields import unit_of
from ..controllers.jt_pd import JtPdController
from ..controllers.osc import OSCController
from ..controllers.zergeroglu import ZergerogluController
from ..paper import TRACKING_TOLERANCE
from .catalog import EW, TOL, TW
from .doc import Block, Figure, Para, Table
from .runs import Context
from .style import WIDE, report_style, save

TORQUE, ERROR = "metrics.torque_norm_l2", "metrics.max_abs_ee"


@dataclass(frozen=True)
class TuningGrid:
    """A tuning study: the controller it tunes and its two gain columns (index names; their units are the schema's).

    ``ships_defaults``: the schema's defaults must be this grid's selection (the experiments/ grids without a
    torque limit); ``used_by`` (study, case): that case's gains must be it instead (the grids under a torque
    limit select the gains of the limited benchmark's baselines); otherwise (the finer benchmarks/ grids) the
    section only says where the selection lies.
    """

    study: str
    controller: type[OSCController] | type[JtPdController] | type[ZergerogluController]
    gains: tuple[str, str]
    ships_defaults: bool = True
    used_by: tuple[str, str] | None = None

    @property
    def units(self) -> tuple[str, str]:
        """The gains' units in this controller's rows (``config.units``: K_p is 1/s^2 for osc, N/m for jt_pd)."""
        row = {"controller.kind": self.controller.model_fields["kind"].default}
        return unit_of(self.gains[0], row), unit_of(self.gains[1], row)


_OSC = (OSCController, ("controller.K_p", "controller.K_d"))
_JT_PD = (JtPdController, ("controller.K_p", "controller.K_v"))
_EQ45 = (ZergerogluController, ("controller.K", "controller.alpha"))
GRIDS = (
    TuningGrid("tuning_osc", *_OSC),
    TuningGrid("tuning_jt_pd", *_JT_PD),
    # issue 20: the same grids under hardware.torque_limit select the limited benchmark's gains
    TuningGrid("tuning_osc_limited", *_OSC, ships_defaults=False, used_by=("benchmark_limited", "osc")),
    TuningGrid("tuning_jt_pd_limited", *_JT_PD, ships_defaults=False, used_by=("benchmark_limited", "jt_pd")),
    # issue 22: the grids on the Panda select the Panda study's baselines' gains
    TuningGrid("tuning_osc_panda", *_OSC, ships_defaults=False, used_by=("panda", "osc")),
    TuningGrid("tuning_jt_pd_panda", *_JT_PD, ships_defaults=False, used_by=("panda", "jt_pd")),
    TuningGrid("tuning_zergeroglu_panda", *_EQ45, ships_defaults=False, used_by=("panda", "eq4.5+implicit")),
    TuningGrid("tuning_fine_osc", *_OSC, ships_defaults=False),  # benchmarks/
    TuningGrid("tuning_fine_jt_pd", *_JT_PD, ships_defaults=False),
)


@dataclass(frozen=True)
class Selection:
    """The gains ``select_gains`` chose, the run that has them, and how many runs met the tolerance."""

    gains: dict[str, float]
    run_id: str
    torque: float  # L2 torque norm over [1, 9] s [N m s^1/2]
    error: float  # max |e^e| over [5, 9] s [m]
    feasible: bool  # the error is within the tolerance
    n_feasible: int
    n_runs: int


def select_gains(runs: pd.DataFrame, gains: Sequence[str], tolerance: float = TRACKING_TOLERANCE,
                 torque: str = TORQUE, error: str = ERROR) -> Selection:
    """The tuning rule of issue 11 on the runs of a grid (one row per run, index columns).

    Among the runs with status "ok" whose ``error`` (max |e^e| over [5, 9] s) is at most
    ``tolerance``, the one with the smallest ``torque`` (L2 torque norm over [1, 9] s); if no run meets
    the tolerance, the best reachable: the smallest error. Exact ties go to the smaller gains (the first
    gain, then the second). Diverged runs, and runs whose metrics are not finite, never win.

    Raises ValueError when no run finished with finite metrics.
    """
    done = runs[(runs["status"] == "ok") & np.isfinite(runs[torque].astype(float))
                & np.isfinite(runs[error].astype(float))]
    if not len(done):
        raise ValueError(f"no finished run with finite {torque} and {error} among {len(runs)} runs")
    feasible = done[done[error].astype(float) <= tolerance]
    pool, key = (feasible, torque) if len(feasible) else (done, error)
    best = pool.sort_values([key, *gains], kind="stable").iloc[0]
    return Selection({g: float(best[g]) for g in gains}, str(best["run_id"]), float(best[torque]), float(best[error]),
                     bool(len(feasible)), len(feasible), len(runs))


def _grid_figure(ctx: Context, df: pd.DataFrame, grid: TuningGrid, sel: Selection) -> str:
    """L2 torque norm over the gain grid; crosses: beyond the tolerance; 'div': diverged; star: the selection."""
    a, b = grid.gains
    xs, ys = sorted(df[a].astype(float).unique()), sorted(df[b].astype(float).unique())
    torque = np.full((len(ys), len(xs)), np.nan)
    for _, r in df.iterrows():
        if r["status"] == "ok":
            torque[ys.index(float(r[b])), xs.index(float(r[a]))] = float(r[TORQUE])
    with report_style():
        fig, ax = plt.subplots(figsize=WIDE)
        ax.grid(False)
        im = ax.imshow(torque, origin="lower", cmap="viridis", aspect="auto")
        fig.colorbar(im, ax=ax, label=f"L2 torque norm over {TW} s [N m s$^{{1/2}}$]")
        for _, r in df.iterrows():
            i, j = ys.index(float(r[b])), xs.index(float(r[a]))
            if r["status"] != "ok":
                ax.text(j, i, "diverged", ha="center", va="center", color="black", fontsize=8)
                continue
            ax.text(j, i + 0.3, f"{float(r[TORQUE]):.1f}", ha="center", va="center", color="white", fontsize=7.5)
            if not float(r[ERROR]) <= TRACKING_TOLERANCE:
                ax.plot(j, i, "x", color="white", ms=9, mew=2)
        ax.plot(xs.index(sel.gains[a]), ys.index(sel.gains[b]), "*", color="#D55E00", ms=16, mec="white")
        ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs])
        ax.set_yticks(range(len(ys)), [f"{y:g}" for y in ys])
        ax.set_xlabel(f"{a.split('.')[-1]} [{grid.units[0]}]")
        ax.set_ylabel(f"{b.split('.')[-1]} [{grid.units[1]}]")
        ax.set_title(f"{grid.study}: x = max |e^e| over {EW} s above {TOL} m, star = selected")
        stem = f"{grid.study}_grid"
        ctx.figures.append(stem)
        return save(fig, ctx.fig_dir, stem)


def _used_by_verdict(ctx: Context, grid: TuningGrid, sel: Selection) -> str:
    """Whether the case that should run this grid's selection (``grid.used_by``) does, read from its stored runs."""
    study, case = grid.used_by
    runs = ctx.study(study)
    runs = runs[runs["case"] == case] if len(runs) else runs
    if not len(runs):
        return f"The case `{case}` of `{study}` runs these gains (`{study}` is not in this store)."
    used = {g: sorted(set(runs[g].astype(float))) for g in grid.gains}
    if all(v == [sel.gains[g]] for g, v in used.items()):
        return f"The case `{case}` of `{study}` runs these gains."
    text = ", ".join(f"{g.split('.')[-1]} = {'/'.join(f'{x:g}' for x in v)}" for g, v in used.items())
    return f"**The case `{case}` of `{study}` runs {text}, not these gains: update it or re-tune.**"


def tuning_section(ctx: Context, study: str) -> list[Block]:
    """The grid's torque map, the selected gains against the schema's defaults, and every run of the grid."""
    grid = next(g for g in GRIDS if g.study == study)
    df = ctx.study(study)
    if not len(df):
        return []
    sel = select_gains(df, grid.gains)
    defaults = grid.controller()
    names = [g.split(".")[-1] for g in grid.gains]
    shipped = {n: float(getattr(defaults, n)) for n in names}
    chosen = ", ".join(f"{n} = {sel.gains[g]:g} {u}" for n, g, u in zip(names, grid.gains, grid.units, strict=True))
    rule = (f"the smallest L2 torque norm over {TW} s among the {sel.n_feasible} of {sel.n_runs} runs with max |e^e| "
            f"over {EW} s within {TOL} m" if sel.feasible else
            f"no run reached {TOL} m, so the best reachable max |e^e| over {EW} s")
    same = all(math.isclose(shipped[n], sel.gains[g]) for n, g in zip(names, grid.gains, strict=True))
    defaults_text = ", ".join(f"{n} = {v:g}" for n, v in shipped.items())
    if grid.used_by is not None:
        verdict = _used_by_verdict(ctx, grid, sel)
    elif same:
        verdict = "These are the schema's defaults, which every study that names the controller without gains uses."
    elif grid.ships_defaults:
        verdict = f"**The schema's defaults ({defaults_text}) are not these gains: re-tune or update them.**"
    else:
        verdict = f"The schema's defaults, selected on the coarser grid of experiments/, are {defaults_text}."
    rows = [{names[0]: float(r[grid.gains[0]]), names[1]: float(r[grid.gains[1]]), "status": r["status"],
             f"L2 torque {TW}": float(r[TORQUE]), f"max |e^e| {EW} [m]": float(r[ERROR]),
             "within tolerance": bool(float(r[ERROR]) <= TRACKING_TOLERANCE),
             "chattering index": float(r["metrics.chattering_index"]), "mean A": float(r["metrics.mean_A"]),
             "selected": r["run_id"] == sel.run_id, "run": f"`{r['run_id']}`"}
            for _, r in df.sort_values(list(grid.gains)).iterrows()]
    done = df.loc[df["status"] == "ok", TORQUE].astype(float)
    spread = (f"Over the {len(done)} finished runs the torque spans {done.min():.4g}-{done.max():.4g} N m s^1/2, the "
              f"largest {100 * (done.max() / done.min() - 1):.0f} % above the least." if len(done) else "")
    return [
        Para(f"Selected: **{chosen}** (run `{sel.run_id}`): {rule}; torque {sel.torque:.4g} N m s^1/2, "
             f"max |e^e| {sel.error:.3g} m. {verdict}"),
        Figure([_grid_figure(ctx, df, grid, sel)], f"L2 torque norm over {TW} s on the grid of `{study}` (value in "
                                                   "each cell); crosses: max |e^e| beyond the tolerance; the star "
                                                   f"is the selected pair. {spread}", key=f"{study}_grid"),
        Table(list(rows[0]), rows, f"Every run of `{study}`", key=f"{study}_runs"),
    ]
