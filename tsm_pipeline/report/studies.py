"""The part of every study's section that is generated from the study's own structure.

- a sentence on what the study varies (``structure.infer_structure``);
- with replicates, a table per point: mean, 95 % Student-t interval, n and the failures (Wilson);
- against each axis, the headline metrics (both torque readings, max |e^e|, chattering index), one
  line per case and value of the other axes, intervals as error bars, log axes where the axis is
  logarithmic, the perfect tracker's torque dashed;
- for a 2-D grid, heat maps of the same metrics;
- for 12 runs or fewer, ||e^e|| and ||v|| of every run against t;
- the figures of the study's ``report:`` block (``pipeline.reportspec``).
"""

from __future__ import annotations

from collections.abc import Collection
from typing import Any

import numpy as np
import pandas as pd

from ..config.fields import split_element
from ..pipeline.reportspec import TIMESERIES_NORMS, FigureSpec
from .catalog import CASE_COLORS, CASE_DASHES, FLOOR_COLOR, CaseStyle, shade
from .data import group, unless_unstored
from .doc import Block, Figure, Para, Table
from .runs import Context, planned_runs, runs_text
from .stats import Interval, t_half_width, t_interval, wilson_interval
from .structure import Param, Structure, column_header, value_text
from .studyfigs import draw_box, draw_heatmaps, draw_metric_lines, draw_overlays, draw_scatter, draw_series
from .tables import HEADLINE, UNITS, metric_header, param_cells

PARTS = frozenset({"points", "axes", "heatmap", "overlays", "extra"})
SMALL = 12  # studies of at most this many runs get every run's time series
MAX_LINES = 10  # lines per figure; more are left out, and the caption says so
FLOOR_OF = {"metrics.torque_norm_integral": "metrics.floor_torque_norm_integral",
            "metrics.torque_norm_l2": "metrics.floor_torque_norm_l2"}
CASE_LOOK = (" Colour: the case, as in every figure of the study; the {within} of one case differ in "
             "shade and line style.")
ERROR_BARS = ("Error bars: the 95 % Student-t interval of the mean over the replicates of each point (n and the "
              "intervals are in the table).")


def group_styles(df: pd.DataFrame, groups: list[pd.Index], styles: dict[str, CaseStyle]) -> list[dict]:
    """The look (color, dash, marker) of each group of rows (``groups``: their index labels) of a figure, from the
    study's case ``styles``: a group of one case takes its case's colour and marker, so that a case looks the same
    in every figure of its study; the groups of one case (values of other axes, runs) differ by shade and dash.
    Groups that mix cases (grouped by a column the cases share), and the several groups of a study with a single
    case, take the colours of ``CASE_COLORS`` in turn instead; one group of several cases is black."""
    cases = [list(dict.fromkeys(df.loc[g, "case"])) for g in groups]
    single = all(len(c) == 1 for c in cases)
    if len(groups) == 1 and not single:
        return [{"color": FLOOR_COLOR, "dash": "-", "marker": "o"}]
    if not single or (len(styles) == 1 and len(groups) > 1):
        return [{"color": CASE_COLORS[i % len(CASE_COLORS)],
                 "dash": CASE_DASHES[i // len(CASE_COLORS) % len(CASE_DASHES)], "marker": "o"}
                for i in range(len(groups))]
    per_case = pd.Series([c[0] for c in cases])
    rank, size = per_case.groupby(per_case).cumcount(), per_case.map(per_case.value_counts())
    return [{"color": shade(styles[case].color, int(j), int(m)),
             "dash": CASE_DASHES[(CASE_DASHES.index(styles[case].dash) + int(j)) % len(CASE_DASHES)],
             "marker": styles[case].marker} for case, j, m in zip(per_case, rank, size, strict=True)]


def _ok(df: pd.DataFrame) -> pd.DataFrame:
    return df[df["status"] == "ok"]


def _not_ok_note(df: pd.DataFrame, how: str = "they are left out of the means and marked x on the axis") -> str:
    """' 2 run(s) did not complete (2 diverged): ``how``.' (what the figure does with them), or ''."""
    bad = df[df["status"] != "ok"]
    if not len(bad):
        return ""
    kinds = ", ".join(f"{n} {s}" for s, n in bad["status"].value_counts().items())
    return f" {len(bad)} run(s) did not complete ({kinds}): {how}."


# --- what the study varies -------------------------------------------------------------------


def describe(name: str, df: pd.DataFrame, st: Structure, spec: dict[str, Any] | None) -> str:
    """One paragraph: the cases and what they differ in, the axes, the replicates and seeds."""
    cases = list(dict.fromkeys(df["case"]))
    parts = [f"{len(cases)} case(s) ({', '.join(f'`{c}`' for c in cases)})"]
    if st.case_params:
        parts[-1] += " differing in " + ", ".join(f"`{p.name}`" for p in st.case_params)
    zips, said = _zip_groups(st, spec), set()
    for p in st.axes:
        paths = zips.get(p.name)
        if paths is not None:  # one zip whose fields are several axes: said once, at its first axis
            if paths not in said:
                said.add(paths)
                cols = [c for a in st.axes if zips.get(a.name) == paths for c in a.columns]
                n = int(df.groupby("case", sort=False)[cols].apply(lambda g: len(g.drop_duplicates())).max())
                parts.append(f"a zip of {n} points over {', '.join(f'`{path}`' for path in paths)} (varied "
                             "together, though not one to one field by field)")
            continue
        n = p.values(df).map(value_text).nunique()
        what = "logarithmic" if p.log else ("numeric" if p.numeric else "categorical")
        with_ = f", varied with {', '.join(f'`{c}`' for c in p.companions)}" if p.companions else ""
        parts.append(f"axis `{p.name}` ({n} values, {what}{with_})")
    if st.replicated:
        sizes = df.groupby(["case", *st.point_columns()], dropna=False, sort=False).size()
        reps = f"{sizes.min()}" if sizes.min() == sizes.max() else f"{sizes.min()} to {sizes.max()}"
        if spec and spec.get("sample"):
            fields = ", ".join(f"`{p}`" for p in spec["sample"]["fields"])
            pairing = "paired: the same draws in every case and point" if spec["sample"]["paired"] else "unpaired"
            parts.append(f"{reps} Monte Carlo samples per point ({pairing}; {fields} drawn from the study seed "
                         f"{spec['seed']} and the sample number)")
        else:
            seed = f" (simulation.seed derived from the study seed {spec['seed']})" if spec else ""
            parts.append(f"{reps} replicates per point{seed}")
    bad = int((df["status"] != "ok").sum())
    return ("**What the study varies**, read from its runs: " + "; ".join(parts)
            + f". {runs_text(len(df), planned_runs(spec))}, {bad} not ok."
            + ("" if st.axes else " It has no axis within a case" + (", so its figure compares the cases."
                                                                            if st.replicated and len(cases) > 1
                                                                            else ", so it has no figure against one.")))


def _zip_groups(st: Structure, spec: dict[str, Any] | None) -> dict[str, tuple[str, ...]]:
    """Axis name -> the paths of the spec's zip that varies it, for each zip that covers two axes or more.

    The structure splits a zip into axes wherever its fields do not determine each other column by column
    (the benchmark's five scenarios: a set point has no radius, two circles differ only in omega); the
    description names the zip instead.
    """
    def varies(path: str, column: str) -> bool:
        return column == path or column.startswith(path + ".") or split_element(column)[0] == path

    out: dict[str, tuple[str, ...]] = {}
    for zipped in (spec or {}).get("zip", []):
        paths = tuple(zipped)
        axes = [a.name for a in st.axes if any(varies(path, c) for path in paths for c in (*a.columns, *a.companions))]
        if len(axes) > 1:
            out.update(dict.fromkeys(axes, paths))
    return out


# --- replicate statistics --------------------------------------------------------------------


def _points(df: pd.DataFrame, st: Structure):
    """(key, rows) per point of the study, in the order of the study (numeric axes ascending)."""
    cols = st.point_columns()
    keyed = df.assign(_case=pd.Categorical(df["case"], list(dict.fromkeys(df["case"]))))
    by = ["_case", *(c for c in cols if pd.api.types.is_numeric_dtype(df[c]))]
    keyed = keyed.sort_values(by, kind="stable")
    return keyed.groupby(["case", *cols], dropna=False, sort=False)


def interval_text(iv: Interval) -> str:
    """'412.3 [401.2, 423.4]', the mean alone for one value, '-' for none."""
    return iv.text(".4g") if isinstance(iv, Interval) and iv.n else "-"


def settled_text(iv: Interval) -> str:
    """The settling time's interval over the runs that settled, or 'none settled'."""
    return interval_text(iv) if isinstance(iv, Interval) and iv.n else "none settled"


def points_table(df: pd.DataFrame, st: Structure, key: str) -> Table:
    """One row per point: its parameters, runs, completed runs n, failures (Wilson 95 %), and the mean with its
    95 % Student-t interval over the completed runs of each headline metric and the settling time."""
    metrics = [*HEADLINE, "metrics.settling_time"]
    headers = {m: metric_header(m, df) + ": mean [95 % CI]" for m in metrics}
    pheads, _ = param_cells(st.params, df.iloc[:0])
    rows = []
    for _, g in _points(df, st):
        ok = _ok(g)
        _, cells = param_cells(st.params, g.iloc[:1])
        bad = len(g) - len(ok)
        rate = wilson_interval(bad, len(g))
        row = {"case": g["case"].iloc[0], "controller": g["label"].iloc[0], **cells[0], "runs": len(g), "n": len(ok),
               "not ok (95 % Wilson)": f"{bad} ({100 * rate.low:.0f}-{100 * rate.high:.0f} %)",
               "settled runs": int(ok["metrics.settling_time"].notna().sum())}
        row.update({headers[m]: t_interval(ok[m]) for m in metrics})
        rows.append(row)
    cols = ["case", "controller", *pheads, "runs", "n", "not ok (95 % Wilson)", *headers.values(), "settled runs"]
    return Table(cols, rows, "Each point over its replicates: n completed runs of the point's runs, the failures with "
                 "their 95 % Wilson interval, and the mean with its 95 % Student-t interval over the completed runs "
                 "(the settling time over the runs that settled)", key=key,
                 formats={**dict.fromkeys(headers.values(), interval_text),
                          headers["metrics.settling_time"]: settled_text}, sources={h: m for m, h in headers.items()})


# --- figures against an axis -----------------------------------------------------------------


def _positions(p: Param, values: pd.Series) -> tuple[pd.Series, list[str] | None]:
    """x of each row: the number itself, or the position of its category (in order of appearance)."""
    if p.numeric:
        return values.astype(float), None
    text = values.map(value_text)
    categories = list(dict.fromkeys(text))
    return text.map({c: i for i, c in enumerate(categories)}).astype(float), categories


def metric_lines(df: pd.DataFrame, st: Structure, axis: Param, metrics: list[str], styles: dict[str, CaseStyle],
                 by: list[Param] | None = None) -> tuple[list[dict], list[str] | None, int]:
    """The lines of a figure against ``axis``: one per case and value of the other axes (or of ``by``), each
    point the mean of the completed runs with its 95 % Student-t interval, in the study's case ``styles``;
    returns (lines, the categories of a categorical axis, how many lines were left out)."""
    x, categories = _positions(axis, axis.values(df))
    if by is None:  # the study's own structure: a line per case and value of the other axes
        parts = [("case", df["case"]), *((p.name, p.values(df).map(value_text)) for p in st.axes if p is not axis)]
        if df["case"].nunique() == 1 and len(parts) > 1:
            parts = parts[1:]
    else:
        parts = [(p.name, p.values(df).map(value_text)) for p in by]
    keys = pd.Series(list(zip(*(values for _, values in parts), strict=True)), index=df.index) if parts else \
        pd.Series([()] * len(df), index=df.index)
    floors = {m: FLOOR_OF[m] for m in metrics if FLOOR_OF.get(m) in df and df[FLOOR_OF[m]].notna().any()}
    df = df[list(dict.fromkeys(["case", "status", *metrics, *floors.values()]))]  # row selections copy only these
    lines = []
    unique = list(dict.fromkeys(keys))
    drawn = unique[:MAX_LINES]  # the lines drawn; the rest are only counted
    looks = group_styles(df, [keys.index[keys == key] for key in drawn], styles)
    for key, look in zip(drawn, looks, strict=True):
        rows = df[keys == key]
        label = ", ".join(str(v) if name == "case" else f"{name} = {v}"
                          for (name, _), v in zip(parts, key, strict=True)) or "all runs"
        xs = np.array(sorted(set(x[rows.index])))
        failed = (rows["status"] != "ok").groupby(x[rows.index]).any()
        ok = _ok(rows)
        stats = ok[metrics].groupby(x[ok.index]).agg(["mean", "std", "count"]).reindex(xs)
        line = {"label": label, **look, "x": xs, "mean": {}, "low": {}, "high": {}, "floor": {},
                "failed": failed[failed].index.to_numpy(float)}
        for m in metrics:
            half = t_half_width(stats[(m, "std")].to_numpy(float), stats[(m, "count")].fillna(0).to_numpy(float))
            line["mean"][m] = stats[(m, "mean")].to_numpy(float)
            line["low"][m], line["high"][m] = line["mean"][m] - half, line["mean"][m] + half
        for m, col in floors.items():  # the perfect tracker of this line's runs, at each x
            line["floor"][m] = rows[col].groupby(x[rows.index]).mean().reindex(xs).to_numpy(float)
        lines.append(line)
    return lines, categories, len(unique) - len(lines)


CASE = Param("case", ("case",), "", False, False)  # the cases as a categorical axis, for replicates at one point


def panel(metric: str, df: pd.DataFrame) -> tuple[str, str, str]:
    """(metric, panel title with its window, y label with its unit) of a figure panel."""
    header = metric_header(metric, df)
    name, _, unit = header.rpartition(" [")
    return metric, name if unit else header, f"[{unit}" if unit else ""


def axis_figure(ctx: Context, name: str, df: pd.DataFrame, st: Structure, axis: Param) -> Figure:
    panels = [panel(m, df) for m in HEADLINE]
    lines, categories, dropped = metric_lines(df, st, axis, list(HEADLINE), ctx.styles(name))
    others = [p.name for p in st.axes if p is not axis]
    title = f"{name}: headline metrics against {axis.name}"
    png = ctx.figure(f"study_{name}_{_stem(axis.name)}", draw_metric_lines, panels, lines, axis.label, axis.log,
                     categories, title)
    against = ("of each case (one point per case, the mean over its replicates)" if axis is CASE else
               f"against `{axis.name}`, one line per "
               f"{'case' + (' and value of ' + ', '.join(f'`{o}`' for o in others) if others else '')}")
    text = (f"**{name}**: both torque-norm readings, max |e^e| and the chattering index {against}; "
            f"{'bars' if categories else 'dashed'}: the torque norm of the perfect tracker."
            + (CASE_LOOK.format(within="values of the other axes") if df["case"].nunique() > 1 else "")
            + (f" {ERROR_BARS}" if st.replicated else "")
            + (" The axis is logarithmic." if axis.log else "") + _not_ok_note(df)
            + (f" {dropped} more line(s) are not drawn (see the tables)." if dropped else ""))
    return Figure([png], text, key=f"study_{name}_{axis.name}")


def _cells(df: pd.DataFrame, xs: pd.Series, ys: pd.Series, x_ticks: list[str], y_ticks: list[str],
           metrics: list[str]) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Per metric the mean over the completed runs of each (y, x) cell of ``df`` (NaN where none completed), and
    the number of runs of each cell that did not complete."""
    ok = _ok(df)
    bad = (df["status"] != "ok").groupby([ys[df.index], xs[df.index]]).sum()
    values = {}
    for m in metrics:
        grid = ok.groupby([ys[ok.index], xs[ok.index]])[m].mean()
        values[m] = np.array([[grid.get((yv, xv), np.nan) for xv in x_ticks] for yv in y_ticks], float)
    return values, np.array([[bad.get((yv, xv), 0) for xv in x_ticks] for yv in y_ticks], int)


HEAT_MARKS = ("a cell with a run that did not complete is marked x (below the mean of the runs that did, if any); "
              "a cell without a run shows '-'")


def heatmap_figure(ctx: Context, name: str, df: pd.DataFrame, st: Structure) -> Figure:
    ax_x, ax_y = st.axes
    panels = [(m, metric_header(m, df)) for m in HEADLINE]
    xs, ys = ax_x.values(df).map(value_text), ax_y.values(df).map(value_text)
    x_ticks = _ordered(ax_x, df, xs)
    y_ticks = _ordered(ax_y, df, ys)
    cases = list(dict.fromkeys(df["case"]))
    maps = [(case, *_cells(df[df["case"] == case], xs, ys, x_ticks, y_ticks, list(HEADLINE))) for case in cases[:4]]
    png = ctx.figure(f"study_{name}_heatmap", draw_heatmaps, maps, panels, ax_x.header, x_ticks, ax_y.header,
                     y_ticks, f"{name}: mean of the headline metrics over the grid")
    more = f" Only the first 4 of {len(cases)} cases are drawn." if len(cases) > 4 else ""
    return Figure([png], f"**{name}**: the mean over the completed runs of each grid point, per case (rows); "
                         f"{HEAT_MARKS}. Colour is logarithmic where a metric spans more than two decades.{more}",
                  key=f"study_{name}_heatmap")


def _ordered(p: Param, df: pd.DataFrame, text: pd.Series) -> list[str]:
    """Tick labels of an axis: ascending numbers, or categories in order of appearance."""
    if p.numeric:
        order = df[p.columns[0]].astype(float).sort_values(kind="stable").index
        return list(dict.fromkeys(text[order]))
    return list(dict.fromkeys(text))


# --- time series of small studies ------------------------------------------------------------


def run_label(row: pd.Series, df: pd.DataFrame, st: Structure) -> str:
    """A run in a legend: its case (if the study has several) and its parameters, or its replicate."""
    parts = [str(row["case"])] if df["case"].nunique() > 1 else []
    parts += [f"{p.name} = {value_text(p.values(df.loc[[row.name]]).iloc[0])}" for p in st.axes]
    if st.replicated:
        parts.append(f"replicate {row['replicate']}")
    return ", ".join(parts) or str(row["case"])


def overlay_figure(ctx: Context, name: str, df: pd.DataFrame, st: Structure) -> Figure:
    runs = []
    done = df[df["status"].isin(["ok", "diverged"])]
    looks = group_styles(done, [pd.Index([i]) for i in done.index], ctx.styles(name))
    for look, (_, row) in zip(looks, done.iterrows(), strict=True):
        ts = ctx.ts(row["run_id"], ("e", "cum"))
        t = ts.index.to_numpy(float)
        cum = group(ts, "cum")[:, 0]
        runs.append({"label": run_label(row, df, st), "color": look["color"], "style": look["dash"], "t": t,
                     "ee": np.linalg.norm(group(ts, "e")[:, :2], axis=1), "t_mid": t[1:],
                     "v_mean": np.diff(cum) / np.diff(t)})
    png = ctx.figure(f"study_{name}_timeseries", draw_overlays, runs, f"{name}: every run against time")
    return Figure([png], f"**{name}**: ||e^e|| and the mean ||v|| over each recording interval (exact, from the "
                         "running integral of ||v||) of every run that was simulated, against t (log scales)."
                  + (CASE_LOOK.format(within="runs") if df["case"].nunique() > 1 else "")
                  + _not_ok_note(df[df["status"] == "failed"]), key=f"study_{name}_timeseries")


# --- the report: block -----------------------------------------------------------------------


def _shows(p: Param, column: str) -> bool:
    """Whether ``column`` is parameter ``p`` or determines it (a zip partner, an element of a vector varied whole)."""
    return column in p.columns or column in p.companions or split_element(column)[0] == p.name


def pooled(df: pd.DataFrame, st: Structure, shown: list[str]) -> list[Param]:
    """What a figure that groups runs by the index columns ``shown`` pools into one group: the study's axes it does
    not show, and its cases where a group would hold runs of several (``CASE``)."""
    out = [p for p in st.axes if not any(_shows(p, c) for c in shown)]
    keys = [df[c].map(value_text) for c in shown] + [p.values(df).map(value_text) for p in out]
    if df["case"].nunique() > 1 and "case" not in shown and (
            not keys or df.groupby(keys, sort=False)["case"].nunique().max() > 1):
        out.append(CASE)
    return out


def _names(params: list[Param]) -> str:
    return ", ".join("the case" if p is CASE else f"`{p.name}`" for p in params)


def extra_figure(ctx: Context, name: str, df: pd.DataFrame, st: Structure, i: int, spec: FigureSpec) -> Figure:
    """The figure ``spec`` of the study's ``report:`` block, in the study's case styles. A line figure splits its
    lines by whatever it would otherwise pool (other axes, cases), so its points and error bars are over the
    replicates of one point; a heat map or box figure that pools runs of several points says so."""
    stem = f"study_{name}_report{i}"
    ok = _ok(df)
    styles = ctx.styles(name)
    by = Param.of_column(df, spec.by) if spec.by else None
    title = spec.title or f"{name}: {spec.y}" + (f" against {spec.x}" if spec.x else "")
    y_label = label_of(spec.y, df)
    note = _not_ok_note(df, "they are not drawn")
    if spec.kind == "line":
        axis = Param.of_column(df, spec.x)
        split = pooled(df, st, [spec.x, *([spec.by] if by else [])])
        lines, categories, dropped = metric_lines(df, st, axis, [spec.y], styles, by=[*([by] if by else []), *split])
        png = ctx.figure(stem, draw_metric_lines, [(spec.y, "", y_label)], lines, column_header(spec.x, df), spec.logx,
                         categories, title, {spec.y: spec.logy})
        text = (f"mean of `{spec.y}` at each `{spec.x}`" + (f", one line per `{spec.by}`" if by else "")
                + (f"{' and' if by else ', one line'} per value of {_names(split)} (a line pools no runs of "
                   "different points or cases)" if split else "")
                + (f". {ERROR_BARS}" if st.replicated else ". One run per point: no error bars.")
                + (f" {dropped} more line(s) are not drawn (see the tables)." if dropped else ""))
        note = _not_ok_note(df)
    elif spec.kind == "scatter":
        x, categories = _positions(Param.of_column(df, spec.x), ok[spec.x])
        parts = list(ok.groupby(spec.by, sort=False)) if by else [("all runs", ok)]
        looks = group_styles(ok, [g.index for _, g in parts], styles)
        groups = [{"label": value_text(v), "color": look["color"], "marker": look["marker"],
                   "x": x[g.index].to_numpy(), "y": g[spec.y].to_numpy()} for (v, g), look in zip(parts, looks,
                                                                                                 strict=True)]
        png = ctx.figure(stem, draw_scatter, groups, column_header(spec.x, df), y_label, spec.logx, spec.logy, title,
                         categories)
        text = f"`{spec.y}` against `{spec.x}`, every completed run" + (f", coloured by `{spec.by}`." if by else ".")
    elif spec.kind == "heatmap":
        xp, yp = Param.of_column(df, spec.x), Param.of_column(df, spec.y)
        xs, ys = df[spec.x].map(value_text), df[spec.y].map(value_text)
        x_ticks, y_ticks = _ordered(xp, df, xs), _ordered(yp, df, ys)
        maps = [(value_text(case), *_cells(g, xs, ys, x_ticks, y_ticks, [spec.z]))
                for case, g in (df.groupby(spec.by, sort=False) if by else [(name, df)])]
        png = ctx.figure(stem, draw_heatmaps, maps, [(spec.z, label_of(spec.z, df))], column_header(spec.x, df),
                         x_ticks, column_header(spec.y, df), y_ticks, title)
        pools = pooled(df, st, [spec.x, spec.y, *([spec.by] if by else [])])
        text = (f"mean of `{spec.z}` over `{spec.x}` and `{spec.y}`" + (f", a row per `{spec.by}`" if by else "")
                + (f"; each cell pools the runs of every value of {_names(pools)}" if pools else "")
                + f"; {HEAT_MARKS}.")
        note = _not_ok_note(df, "they are marked x in their cells")
    elif spec.kind == "box":
        key = spec.x or "case"
        parts = list(ok.groupby(key, sort=False))
        looks = group_styles(ok, [g.index for _, g in parts], styles)
        groups = [(value_text(v), g[spec.y].to_numpy(float), look["color"]) for (v, g), look in zip(parts, looks,
                                                                                                    strict=True)]
        png = ctx.figure(stem, draw_box, groups, column_header(key, df), y_label, spec.logy, title)
        pools = pooled(df, st, [key])
        text = (f"`{spec.y}` of the completed runs per `{key}`: median, quartiles, whiskers at 1.5 IQR, every run a dot"
                + (f"; each box pools the runs of every value of {_names(pools)}." if pools else "."))
    else:  # timeseries
        png, text = _series_figure(ctx, stem, df, st, spec, by, title, styles)
        note = _not_ok_note(df[df["status"] == "failed"], "they have no series to draw")
    return Figure([png], f"**{name}**, from its `report:` block: {text}" + note, key=stem)


def _series_figure(ctx: Context, stem: str, df: pd.DataFrame, st: Structure, spec: FigureSpec, by: Param | None,
                   title: str, styles: dict[str, CaseStyle]) -> tuple[str, str]:
    done = df[df["status"].isin(["ok", "diverged"])]
    shown = done.iloc[:24]
    if by:  # a colour per value of by (its case's, where each value is one case)
        values = list(dict.fromkeys(shown[spec.by]))
        looks = dict(zip(values, group_styles(shown, [shown.index[shown[spec.by] == v] for v in values], styles),
                         strict=True))
        look_of = [looks[v] for v in shown[spec.by]]
    else:  # a run each: its case's colour, a shade per run of the case
        look_of = group_styles(shown, [pd.Index([i]) for i in shown.index], styles)
    runs = []
    for look, (_, row) in zip(look_of, shown.iterrows(), strict=True):
        ts = ctx.ts(row["run_id"])
        cols, label, unit = TIMESERIES_NORMS.get(spec.y, ((spec.y,), spec.y, ""))
        y = np.linalg.norm(ts[[c for c in cols if c in ts]].to_numpy(float), axis=1) if spec.y in TIMESERIES_NORMS \
            else ts[spec.y].to_numpy(float)
        runs.append({"label": f"{spec.by} = {value_text(row[spec.by])}" if by else run_label(row, df, st),
                     "color": look["color"], "style": look["dash"], "t": ts.index.to_numpy(float), "y": y})
    y_label = f"{label} [{unit}]" if unit else label
    png = ctx.figure(stem, draw_series, runs, y_label, spec.logx, spec.logy, title)
    more = f" The first 24 of {len(done)} runs are drawn." if len(done) > 24 else ""
    return png, f"`{spec.y}` against t, one line per run" + (f", coloured by `{spec.by}`." if by else ".") + more


def label_of(column: str, df: pd.DataFrame) -> str:
    """An index column as an axis label: a metric with its window and unit, a field with its unit."""
    return metric_header(column, df) if column in UNITS else column_header(column, df)


def _stem(text: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in text).strip("_")


# --- the section -----------------------------------------------------------------------------


def generated_blocks(ctx: Context, name: str, df: pd.DataFrame, parts: Collection[str] = PARTS) -> list[Block]:
    """The blocks of a study's section generated from its structure (``parts``: which of ``PARTS``)."""
    if not len(df):
        return []
    spec = ctx.specs.get(name)
    st = ctx.structure(name)
    blocks: list[Block] = [Para(describe(name, df, st, spec))]
    if st.replicated and "points" in parts:
        blocks.append(points_table(df, st, key=f"points_{name}"))
    if "axes" in parts:
        blocks += [axis_figure(ctx, name, df, st, axis) for axis in st.axes]
        if st.replicated and not st.axes and df["case"].nunique() > 1:
            blocks.append(axis_figure(ctx, name, df, st, CASE))
    if "heatmap" in parts and len(st.axes) == 2:
        blocks.append(heatmap_figure(ctx, name, df, st))
    made: list[Block | str] = []
    if "overlays" in parts and len(df) <= SMALL and (df["status"] != "failed").any():
        made.append(unless_unstored(f"The figure of {name}'s runs against time",
                                    lambda: overlay_figure(ctx, name, df, st)))
    if "extra" in parts and spec:
        made += [unless_unstored(f"Figure {i + 1} of {name}'s report: block",
                                 lambda i=i, f=f: extra_figure(ctx, name, df, st, i, FigureSpec.model_validate(f)))
                 for i, f in enumerate(spec.get("report", []))]
    return blocks + [Para(b) if isinstance(b, str) else b for b in made]
