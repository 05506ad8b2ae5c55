"""Tables built straight from index rows (every number is a metric of the index, unchanged)."""

from __future__ import annotations

import math

import pandas as pd

from .doc import Table

# index column -> table column
METRIC_COLUMNS = {
    "torque_norm_integral": "torque norm, integral reading [N m s]",
    "torque_norm_l2": "torque norm, L2 reading [N m s^1/2]",
    "max_abs_ee": "max |e^e| [5, 9] [m]",
    "max_abs_ea": "max |e^a| [5, 9] [1/rad]",
    "settling_time": "settling time (|e^e| < 1e-3) [s]",
    "chattering_index": "chattering index [N m/s]",
    "peak_torque": "peak ||v|| [N m]",
    "mean_A": "mean A [5, 9]",
}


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


# enriched-index column -> table column, for the parameters a study varies
PARAM_COLUMNS = {"dt": "dt [s]", "epsilon": "epsilon", "noise_level": "noise level", "x_hat_error": "||X_hat - X|| [m]",
                 "seed": "seed", "variant": "as-printed switch"}


def run_rows(df: pd.DataFrame, metrics=tuple(METRIC_COLUMNS), params: tuple[str, ...] = ()) -> list[dict]:
    """One table row per index row: controller, case, parameters, status, the metrics (raw values), the run id."""
    rows = []
    for _, r in df.iterrows():
        row = {"controller": r["label"], "case": r["case"]}
        row.update({PARAM_COLUMNS[p]: r.get(p) for p in params})
        row.update({"status": status_text(r), "run": str(r["run_id"])[:10]})
        row.update({METRIC_COLUMNS[m]: _float(r.get(m)) for m in metrics})
        rows.append(row)
    return rows


def _float(x) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def metrics_table(df: pd.DataFrame, caption: str, key: str = "", metrics=tuple(METRIC_COLUMNS),
                  params: tuple[str, ...] | None = None) -> Table:
    """The metrics of a set of runs, as stored; ``params`` default to the parameters that vary in ``df``."""
    if params is None:
        params = varied_params(df)
    cols = ["controller", "case", *(PARAM_COLUMNS[p] for p in params), "status", *(METRIC_COLUMNS[m] for m in metrics),
            "run"]
    return Table(cols, run_rows(df, metrics, params), caption, key=key)


def varied_params(df: pd.DataFrame) -> tuple[str, ...]:
    """The report's parameters that take more than one value in ``df``."""
    out = []
    for p in PARAM_COLUMNS:
        if p in df and df[p].astype(str).nunique() > 1:
            out.append(p)
    return tuple(out)


def options_table(df: pd.DataFrame, key: str = "") -> Table:
    """Which options produced each run: the settings that differ from the paper's defaults."""
    seen, rows = set(), []
    for _, r in df.iterrows():
        k = (r["case"], r["options"])
        if k in seen:
            continue
        seen.add(k)
        rows.append({"case": r["case"], "controller": r["label"], "settings that differ from RunConfig()": r["options"]
                     or "(none: the paper's Section 4 setting)"})
    return Table(["case", "controller", "settings that differ from RunConfig()"], rows,
                 "Options of each case (NOTES.md defaults otherwise)", formats={}, key=key)


