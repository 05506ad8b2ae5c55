"""A study's structure, read from its index rows: the parameters its cases set and the axes it varies.

Nothing here needs the study file. Within a case, a grid axis or a zip group is a set of index
columns that vary together (one-to-one: ``simulation.dt`` with ``simulation.control_period``, or
the three elements of a vector varied whole); between cases, the parameters are the columns whose
values differ among the cases that have them (a Zergeroglu case has no ``controller.c``, which is
not a difference). Replicates are the runs that share a case and a point (``simulation.seed``,
derived from the study seed, is not an axis). The stored specification, when there is one, orders
the axes as the study lists them, and names the fields its ``sample:`` block draws: those vary from
sample to sample and are not axes, so the samples of a point are its replicates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from ..config.fields import column_unit, split_element
from ..config.schemas import RunConfig
from .data import METRIC_COLUMNS

_SECTIONS = tuple(RunConfig.model_fields)
_NOT_PARAMS = {"simulation.seed", "schema_version"}


@dataclass(frozen=True)
class Param:
    """A varied parameter: its name (an index column, or a vector varied whole), the index columns that
    hold it, its unit and values, whether they are numbers and logarithmically spaced."""

    name: str
    columns: tuple[str, ...]
    unit: str
    numeric: bool
    log: bool
    companions: tuple[str, ...] = ()  # zip partners shown beside it (simulation.control_period beside dt)

    @property
    def header(self) -> str:
        return f"{self.name} [{self.unit}]" if self.unit else self.name

    @property
    def label(self) -> str:
        """The name as an axis label: 'controller.epsilon [m/s]', log noted."""
        return self.header + (" (log scale)" if self.log else "")

    @classmethod
    def of_column(cls, df: pd.DataFrame, column: str) -> Param:
        """An index column of ``df`` as a parameter (numeric, logarithmic, unit as ``_param`` reads them)."""
        return _param([column], df)

    def values(self, df: pd.DataFrame) -> pd.Series:
        """The parameter's value in each row: a number, a string, or a tuple for a vector."""
        if len(self.columns) == 1:
            return df[self.columns[0]]
        return pd.Series(list(zip(*(df[c] for c in self.columns), strict=True)), index=df.index, dtype=object)


@dataclass
class Structure:
    """What a study varies: parameters that differ between its cases, axes within them, replicates."""

    case_params: list[Param] = field(default_factory=list)
    axes: list[Param] = field(default_factory=list)
    replicated: bool = False
    drawn: list[Param] = field(default_factory=list)  # the fields a sample: block draws (not axes)

    @property
    def params(self) -> list[Param]:
        return [*self.case_params, *self.axes]

    def point_columns(self) -> list[str]:
        """The index columns that identify a point of the study (with ``case``; zip partners follow their axis)."""
        return [c for p in self.params for c in p.columns]


def config_columns(df: pd.DataFrame) -> list[str]:
    """The configuration columns of the index (not the run's metrics, status or timings)."""
    metrics = set(METRIC_COLUMNS)
    return [c for c in df.columns if c.split(".")[0] in _SECTIONS and c not in metrics and c not in _NOT_PARAMS]


def is_log_spaced(values: np.ndarray) -> bool:
    """True for positive values whose ratios are more regular than their differences (1e-3, 1e-2, 1e-1;
    25, 50, 100), or two values a decade or more apart."""
    v = np.unique(np.asarray(values, float))
    v = v[np.isfinite(v)]
    if v.size < 2 or v[0] <= 0:
        return False
    if v.size == 2:
        return v[1] / v[0] >= 10
    ratios, diffs = v[1:] / v[:-1], np.diff(v)
    cv = lambda a: float(np.std(a) / np.mean(a))  # noqa: E731
    return v[-1] / v[0] >= 4 and cv(ratios) < cv(diffs)


def _numeric(col: pd.Series) -> bool:
    values = col.dropna()
    return len(values) > 0 and all(isinstance(v, int | float | np.integer | np.floating) and not isinstance(v, bool)
                                   for v in values.tolist())


def _param(columns: list[str], df: pd.DataFrame) -> Param:
    bases = {split_element(c)[0] for c in columns}
    first = columns[0]
    if len(bases) == 1 and len(columns) > 1 and all(split_element(c)[1] is not None for c in columns):
        name, shown = bases.pop(), tuple(columns)  # a vector varied whole: one parameter
        companions: tuple[str, ...] = ()
    else:  # a grid axis or a zip group; a vector among the zip partners is shown whole
        name, shown = first, (first,)
        companions = tuple(dict.fromkeys(_vector_of(c, df) for c in columns[1:]))
    numeric = len(shown) == 1 and _numeric(df[first])
    log = bool(numeric and is_log_spaced(df[first].dropna().to_numpy(float)))
    return Param(name, shown, column_unit(df, first if len(shown) == 1 else name), numeric, log, companions)


def _vector_of(column: str, df: pd.DataFrame) -> str:
    """The vector an element column belongs to (``evaluation.torque_window[1]`` -> ``evaluation.torque_window``) when
    the index holds all its elements, else the column itself."""
    base, index = split_element(column)
    return base if index is not None and f"{base}[0]" in df else column


def column_values(df: pd.DataFrame, name: str) -> pd.Series:
    """An index column, or a vector from its element columns ``name[0]``, ``name[1]``, ... as tuples."""
    if name in df:
        return df[name]
    elements = [c for c in df.columns if split_element(c)[0] == name and split_element(c)[1] is not None]
    return pd.Series(list(zip(*(df[c] for c in elements), strict=True)), index=df.index, dtype=object)


def _one_to_one(df: pd.DataFrame, a: str, b: str) -> bool:
    """True if, within every case, the values of columns a and b determine each other (a zip group)."""
    pairs = df[["case", a, b]]
    return bool(pairs.groupby(["case", a], dropna=False)[b].nunique(dropna=False).max() == 1
                and pairs.groupby(["case", b], dropna=False)[a].nunique(dropna=False).max() == 1)


def infer_structure(df: pd.DataFrame, spec: dict[str, Any] | None = None) -> Structure:
    """The structure of one study's index rows (``spec``: its stored specification, for the axes' order)."""
    if not len(df):
        return Structure()
    # Monte Carlo draws: not axes; in the spec's order (a set's order changes with each interpreter's string hash)
    drawn = list(dict.fromkeys((spec or {}).get("sample") and spec["sample"]["fields"] or ()))
    config = df[[c for c in config_columns(df) if c not in drawn and split_element(c)[0] not in drawn]]
    varying = config.loc[:, config.nunique(dropna=False) > 1]
    per_case = varying.groupby(df["case"], sort=False)
    within = per_case.nunique(dropna=False).max() > 1
    complete = varying.notna().groupby(df["case"], sort=False).all().sum() > 1  # set in two cases or more
    axis_cols = list(within[within].index)
    case_cols = [c for c in varying.columns if not within[c] and complete[c] and varying[c].dropna().nunique() > 1]
    groups: list[list[str]] = []
    for c in axis_cols:
        for g in groups:
            if _one_to_one(df, g[0], c):
                g.append(c)
                break
        else:
            groups.append([c])
    order = [*(spec or {}).get("grid", {}), *(p for grp in (spec or {}).get("zip", []) for p in grp)]

    def rank(g: list[str]) -> float:
        hits = [i for i, p in enumerate(order) for c in g if c == p or split_element(c)[0] == p]
        return min(hits) if hits else math.inf

    groups.sort(key=rank)
    replicated = bool(df.groupby(["case", *axis_cols], dropna=False, sort=False).size().max() > 1)
    # a drawn vector is its element columns; its whole-vector column (null in the runs that hold no vector) is not
    # a second parameter
    elements = {f: [c for c in df.columns if split_element(c)[0] == f and split_element(c)[1] is not None]
                for f in drawn}
    draws = [elements[f] or [c for c in df.columns if c == f] for f in drawn]
    return Structure([_param([c], df) for c in case_cols], [_param(g, df) for g in groups], replicated,
                     [_param(cols, df) for cols in draws if cols])


def column_header(column: str, df: pd.DataFrame | None = None) -> str:
    """An index column with its unit, as a table header: 'simulation.control_period [s]'; the unit of the rows of
    ``df`` that hold it, each unit with its rows where they differ: 'controller.K_p [1/s^2 (osc), N/m (jt_pd)]'."""
    unit = column_unit(df, column)
    return f"{column} [{unit}]" if unit else column


def value_text(value: Any) -> str:
    """A parameter value as a table or legend shows it: 1e-05, 0.1, (0.4, 0.36, 0.3), boundary_layer; "-" where the
    parameter does not apply to the run (NaN or missing in the index, e.g. controller.K_p of a TSM run, or every
    element of a vector such as trajectory.center of a set point)."""
    if isinstance(value, tuple):
        parts = [value_text(v) for v in value]
        return "-" if parts and all(p == "-" for p in parts) else "(" + ", ".join(parts) + ")"
    if isinstance(value, float | np.floating):
        return "-" if math.isnan(value) else f"{float(value):g}"
    if value is None or value is pd.NA:
        return "-"
    return str(value)
