"""Tables built straight from index rows (every number is a metric of the index, unchanged).

Metric headers show the window each metric was read over (the runs' ``evaluation`` section); where the
runs of a table differ in it, the header names the field and the window columns are among the
varied parameters. Varied parameters get a column each, with their units (``structure``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import pandas as pd

from ..sim.metrics import METRICS, WINDOW_OF
from .doc import Table, fmt_num
from .structure import Param, Structure, column_header, column_values, infer_structure, value_text

_NAMES = {
    "torque_norm_integral": "torque norm (integral)",
    "torque_norm_l2": "torque norm (L2)",
    "max_abs_ee": "max |e^e|",
    "max_abs_ea": "max |e^a|",
    "settling_time": "settling time",
    "chattering_index": "chattering index",
    "peak_torque": "peak ||v||",
    "mean_A": "mean A",
}
UNITS = {f"metrics.{q.name}": q.unit for q in METRICS}
ALL_METRICS = tuple(UNITS)
HEADLINE = ("metrics.torque_norm_integral", "metrics.torque_norm_l2", "metrics.max_abs_ee", "metrics.chattering_index")


def window_of(df: pd.DataFrame, name: str) -> tuple[float, float] | None:
    """The ``evaluation.<name>`` window [s] shared by every row of ``df``, or None if the rows differ."""
    cols = [f"evaluation.{name}[0]", f"evaluation.{name}[1]"]
    pairs = df[cols].astype(float).drop_duplicates() if len(df) else df[cols].iloc[:0]  # vectorised: 10^4 rows
    return (float(pairs.iat[0, 0]), float(pairs.iat[0, 1])) if len(pairs) == 1 else None


def metric_header(metric: str, df: pd.DataFrame) -> str:
    """'max |e^e| [5, 9] s [m]': the metric's name, the window of ``df``'s runs (or the field that holds each
    run's window, where they differ) and its unit."""
    name = metric.removeprefix("metrics.")
    unit = f" [{UNITS[metric]}]" if UNITS[metric] != "1" else ""
    window = WINDOW_OF[name]
    if window is not None:
        span = window_of(df, window)
        where = f" [{span[0]:g}, {span[1]:g}] s" if span else f" over its {window}"
    elif name == "settling_time":
        thresholds = set(df["evaluation.settling_threshold"].astype(float)) if len(df) else set()
        where = f" (< {thresholds.pop():g} m)" if len(thresholds) == 1 else " (below its settling_threshold)"
    else:
        where = ""
    return f"{_NAMES[name]}{where}{unit}"


def status_text(row: pd.Series | dict) -> str:
    """'ok', or 'diverged at t = 3.21 s (reason)', or 'failed: error'."""
    status = str(row.get("status", ""))
    if status == "ok":
        return "ok"
    if status == "diverged":
        t = row.get("t_stop")
        reason = row.get("reason")
        when = f" at t = {t:.4g} s" if isinstance(t, float) and not math.isnan(t) else ""
        why = f" ({reason})" if isinstance(reason, str) and reason else ""
        return f"diverged{when}{why}"
    err = row.get("error")
    return f"{status}: {err}" if isinstance(err, str) and err else status


def param_cells(params: Sequence[Param], df: pd.DataFrame) -> tuple[list[str], list[dict[str, str]]]:
    """Column headers and, per row of ``df``, the text of each varied parameter (zip companions beside it)."""
    headers, values = [], {}
    for p in params:
        shown = [(p.header, p.values(df)), *((column_header(c, df), column_values(df, c)) for c in p.companions)]
        for header, vals in shown:
            headers.append(header)
            values[header] = vals.map(value_text)
    rows = [{h: values[h].iloc[i] for h in headers} for i in range(len(df))]
    return headers, rows


def _float(x) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def run_rows(df: pd.DataFrame, metrics: Sequence[str] = ALL_METRICS, params: Sequence[Param] = (),
             headers: dict[str, str] | None = None) -> list[dict]:
    """One row per index row: controller, case, parameters, status, the metrics (raw values), the run id."""
    headers = headers or {m: metric_header(m, df) for m in metrics}
    _, cells = param_cells(params, df)
    needed = ["label", "case", "run_id", "status", "t_stop", "reason", "error", *metrics]
    rows = []
    for r, pcells in zip(df.reindex(columns=needed).to_dict("records"), cells, strict=True):
        row = {"controller": r["label"], "case": r["case"], **pcells,
               "status": status_text(r), "run": str(r["run_id"])[:10]}
        row.update({headers[m]: _float(r.get(m)) for m in metrics})
        rows.append(row)
    return rows


def metrics_table(df: pd.DataFrame, caption: str, key: str = "", metrics: Sequence[str] = ALL_METRICS,
                  structure: Structure | None = None) -> Table:
    """The metrics of a set of runs, as stored, with a column per parameter the runs vary (with units).

    ``Table.sources`` maps each metric column to its index column.
    """
    structure = structure or infer_structure(df)
    params = structure.params
    if structure.drawn:  # a Monte Carlo: the sample number (index column replicate) and the drawn values
        params = [*params, Param("sample", ("replicate",), "", True, False), *structure.drawn]
    elif structure.replicated and "simulation.seed" in df:
        params = [*params, Param("simulation.seed", ("simulation.seed",), "", True, False)]
    headers = {m: metric_header(m, df) for m in metrics}
    pheads, _ = param_cells(params, df.iloc[:0])
    cols = ["controller", "case", *pheads, "status", *headers.values(), "run"]
    settling = {headers[m]: settling_text for m in metrics if m == "metrics.settling_time"}
    return Table(cols, run_rows(df, metrics, params, headers), caption, key=key, formats=settling,
                 sources={h: m for m, h in headers.items()})


def settling_text(x) -> str:
    """A settling time, or 'not settled' for a run whose ||e^e|| never stays below the threshold (NaN)."""
    return "not settled" if isinstance(x, float) and math.isnan(x) else fmt_num(x)


NO_OPTIONS = "(none: the paper's Section 4 setting)"


def options_table(df: pd.DataFrame, key: str = "") -> Table:
    """Which options produced each case: the settings shared by its runs that differ from the paper's defaults,
    and the settings its runs vary."""
    rows = []
    for case, g in df.groupby("case", sort=False):
        sets = [set(filter(None, str(o).split("; "))) for o in g["options"]]
        common = set.intersection(*sets) if sets else set()
        varied = sorted({item.split("=")[0] for s in sets for item in s - common})
        shown = [item for item in str(g["options"].iloc[0]).split("; ") if item in common]
        rows.append({"case": case, "controller": ", ".join(dict.fromkeys(g["label"])), "runs": len(g),
                     "settings that differ from RunConfig()": "; ".join(shown) or NO_OPTIONS,
                     "varied across its runs": ", ".join(varied) or "-"})
    cols = ["case", "controller", "runs", "settings that differ from RunConfig()", "varied across its runs"]
    return Table(cols, rows, "Options of each case (the defaults of docs/interpretation.md otherwise)", key=key)
