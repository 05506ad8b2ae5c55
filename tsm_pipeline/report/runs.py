"""The run index with the few columns the report derives from it, and the per-run reads, in one context.

Everything the tables and aggregations need is an index column (``controller.epsilon``,
``simulation.dt``, ``metrics.torque_norm_l2``, ...), used under its index name. The columns derived
here, vectorised over the index, are the ones no single index column holds: ``label`` (the paper's
equation numbers), ``order``, ``noise_level``, ``x_hat_error``, ``variant`` and ``options``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from pydantic import ValidationError

from ..config.schemas import RunConfig
from ..pipeline.study import Study
from ..store import METRIC_COLUMNS, flatten
from .catalog import NAMING_FIELDS, CaseStyle, case_styles, controller_name, label_order
from .data import CachedSource, RunSource
from .render import Drawing, FigureJob
from .structure import Structure, infer_structure

# The "as printed" switches (docs/interpretation.md): (index column, default value) -> short name.
AS_PRINTED = {
    ("controller.r_sign", "desired_minus_actual"): "r = qd - qd_r (printed sign of r)",
    ("controller.null_space_sign", "descend"): "null-space term climbs A (printed sign)",
    ("objective.null_space", "normalized"): "unnormalised N",
    ("controller.norms", "paper"): "W from true norms",
}
_SECTIONS = tuple(RunConfig.model_fields)  # the top-level sections of a configuration: its index columns


def _column(runs: pd.DataFrame, name: str, default=np.nan) -> pd.Series:
    """An index column as objects, ``default`` where it is missing (or absent altogether)."""
    if name not in runs:
        return pd.Series(default, index=runs.index, dtype=object)
    col = runs[name].astype(object)
    return col.where(runs[name].notna(), default)


def derived_columns(runs: pd.DataFrame) -> pd.DataFrame:
    """label, family, order, noise_level, x_hat_error, variant and options of every index row."""
    family, label = case_labels(runs)
    noise = _column(runs, "uncertainty.noise.kind", "none")
    level = np.select([noise == "white", noise != "none"],
                      [_column(runs, "uncertainty.noise.std"), _column(runs, "uncertainty.noise.scale")], 0.0)
    x_hat = np.array([_column(runs, f"uncertainty.X_hat[{i}]") - _column(runs, f"robot.X[{i}]") for i in range(3)],
                     float).reshape(3, len(runs))
    variant = [", ".join(name for (col, default), name in AS_PRINTED.items()
                         if isinstance(value.get(col), str) and value[col] != default)
               for value in runs.reindex(columns=[c for c, _ in AS_PRINTED]).to_dict("records")]
    return pd.DataFrame({"label": label, "family": family, "order": label.map(label_order),
                         "noise_level": level.astype(float), "x_hat_error": np.linalg.norm(x_hat, axis=0),
                         "variant": variant, "options": non_default_options(runs)}, index=runs.index)


# --- the options of a run: where its configuration differs from the paper's defaults -----------

_KINDS = ("controller.kind", "uncertainty.noise.kind", "trajectory.kind", "robot.kind", "robot.dynamics.kind")
_DEFAULTS = flatten(RunConfig().model_dump(mode="json"))


def _defaults(kinds: dict[str, str]) -> dict[str, object]:
    """Flattened defaults, in RunConfig's field order, of a configuration whose sections have these kinds:
    each such section at its own kind's defaults (a kind without defaults, e.g. white noise, compares its
    fields with nothing). The kind fields keep RunConfig()'s kinds, so a changed kind is itself an option."""
    out = dict(_DEFAULTS)
    for path, kind in kinds.items():
        if kind == _DEFAULTS.get(path):
            continue
        prefix = path.removesuffix("kind")
        nested: dict = {"kind": kind}
        for part in reversed(prefix.strip(".").split(".")):
            nested = {part: nested}
        try:
            section = {k: v for k, v in flatten(RunConfig.model_validate(nested).model_dump(mode="json")).items()
                       if k.startswith(prefix)}
        except ValidationError:
            section = {}
        section[path] = _DEFAULTS[path]
        at = next(i for i, k in enumerate(out) if k.startswith(prefix))  # the section keeps its place
        rest = [(k, v) for k, v in out.items() if not k.startswith(prefix)]
        out = dict(rest[:at] + list(section.items()) + rest[at:])
    return out


def _same(a, b) -> bool:
    missing_a = a is None or a is pd.NA or (isinstance(a, float) and np.isnan(a))
    missing_b = b is None or (isinstance(b, float) and np.isnan(b))
    if missing_a or missing_b:
        return missing_a and missing_b
    if isinstance(b, bool) or isinstance(a, (bool, np.bool_)):
        return bool(a) == b
    if isinstance(b, (int, float)) and not isinstance(a, str):
        return float(a) == float(b)
    return a == b


def _short(v) -> str:
    if isinstance(v, list | tuple):
        return "(" + ", ".join(_short(x) for x in v) + ")"
    if isinstance(v, float | np.floating):
        return f"{float(v):g}"
    if isinstance(v, np.integer):
        return str(int(v))
    return str(v)


def _missing(values: pd.Series) -> np.ndarray:
    """Per row: None, NA or NaN (what ``_same`` reads as missing)."""
    return values.isna().to_numpy(bool)


def _differs(values: pd.Series, default) -> np.ndarray:
    """Per row: ``not _same(value, default)``, vectorised (the index has 10^4 rows and 10^2 columns)."""
    default_missing = default is None or (isinstance(default, float) and np.isnan(default))
    if values.dtype.kind in "fi" and (default_missing or (isinstance(default, int | float)
                                                          and not isinstance(default, bool))):
        missing = _missing(values)
        if default_missing:
            return ~missing
        return missing | (values.to_numpy(float) != float(default))
    codes, uniques = pd.factorize(values, use_na_sentinel=True)  # _same on each distinct value only
    same = np.array([not _same(u, default) for u in uniques] + [not default_missing], bool)
    return same[codes]


def _shorts(values: pd.Series) -> list[str | None]:
    """``_short`` of each value, None where it is missing; a float column at once (``%g`` is ``_short``'s format)."""
    missing = _missing(values)
    if values.dtype.kind == "f":
        text = np.char.mod("%g", values.to_numpy(float)).astype(object)
    else:
        text = np.array([_short(v) for v in values.to_numpy(object)], object)
    text[missing] = None
    return list(text)


def non_default_options(runs: pd.DataFrame) -> pd.Series:
    """The settings in which each row's configuration differs from the paper's defaults, dotted, '; '-separated.

    Read from the index's configuration columns. A section whose ``kind`` differs from the default (e.g.
    the Zergeroglu controller) is compared with that kind's own defaults, so only the settings a user
    chose are listed; a vector is shown whole, ``uncertainty.X_hat=(0.4, 0.36, 0.3)``. Computed a column at a
    time (a row at a time took 36 s on a 10^4-run Monte Carlo).
    """
    measured = set(METRIC_COLUMNS)  # results: metrics.<name>, not a section of the configuration
    config = [c for c in runs.columns if c.split(".")[0].split("[")[0] in _SECTIONS and c not in measured]
    out = pd.Series("", index=runs.index, dtype=object)
    kinds = [k for k in _KINDS if k in runs]
    groups = runs.groupby([_column(runs, k, _DEFAULTS[k]) for k in kinds]) if kinds else [((), runs)]
    bases: dict[str, list[str]] = {}
    for col in config:
        bases.setdefault(col.split("[")[0], []).append(col)
    for combo, rows in groups:
        default = _defaults(dict(zip(kinds, combo if isinstance(combo, tuple) else (combo,), strict=True)))
        place = {k.split("[")[0]: n for n, k in enumerate(default)}
        texts: list[tuple[str, pd.Series]] = []  # (base, its text where the row differs, else "")
        for base, cols in bases.items():
            text = None
            taken = np.zeros(len(rows), bool)
            for col in cols:  # the first column of a base that differs (and is present) names it, as per row
                values = rows[col]
                hit = _differs(values, default.get(col)) & ~taken & ~_missing(values)  # a kind without it: no
                if hit.any() and text is None:
                    text = pd.Series("", index=rows.index, dtype=object)
                if "[" in col:  # a vector: show every present component of the row
                    if hit.any():
                        vector = rows[[c for c in cols if "[" in c]]
                        at = np.flatnonzero(hit)
                        shown = np.array([_shorts(vector[c].iloc[at]) for c in vector], object).T
                        text.iloc[at] = [f"{base}=(" + ", ".join(v for v in vs if v is not None) + ")" for vs in shown]
                else:
                    if hit.any():
                        text.iloc[np.flatnonzero(hit)] = [f"{base}={_short(v)}" for v in values[hit]]
                taken |= hit
            if text is not None and taken.any():
                texts.append((base, text))
        texts.sort(key=lambda bt: place.get(bt[0], len(place)))
        if texts:
            joined = pd.DataFrame({i: t for i, (_, t) in enumerate(texts)}).to_numpy(object)
            out[rows.index] = ["; ".join(x for x in row if x) for row in joined]
    return out


def case_labels(runs: pd.DataFrame) -> tuple[pd.Series, pd.Series]:
    """Per index row: the controller's name by the paper's equation numbers (``catalog.controller_name``) and its
    label, the name with every setting of the ``controller:`` section that differs from what the name states,
    e.g. "(3.13),(3.23) switching=implicit" or "osc null_space=torque".

    So no two cases of a study share a label unless their controller sections are the same. A setting that
    varies within the row's case (a grid axis such as ``controller.epsilon``, or a drawn field) is not added:
    the label names the case, and the axis is shown as an axis.
    """
    prefix = "controller."
    columns = [c for c in runs.columns if c.startswith(prefix)]
    if {"study", "case"} <= set(runs.columns) and len(runs) and columns:  # what varies within each row's case
        counts = runs.groupby(["study", "case"], sort=False)[columns].transform("nunique", dropna=False)
        within = counts.to_numpy() > 1
    else:
        within = np.zeros((len(runs), len(columns)), bool)
    combos = pd.Series(list(zip(*(_column(runs, c, d) for c, d in NAMING_FIELDS.items()), strict=True)),
                       index=runs.index, dtype=object)
    codes, uniques = pd.factorize(combos)
    family = pd.Series("", index=runs.index, dtype=object)
    added = np.full((len(runs), len(columns)), None, dtype=object)
    for code, combo in enumerate(uniques):
        name, section = controller_name(dict(zip(NAMING_FIELDS, combo, strict=True)))
        at = np.flatnonzero(codes == code)
        family.iloc[at] = name
        try:
            stated = flatten(RunConfig.model_validate({"controller": section}).model_dump(mode="json"))
        except ValidationError:  # a kind this package no longer knows: its name alone
            continue
        rows = runs.iloc[at]
        for j, col in enumerate(columns):
            hit = _differs(rows[col], stated.get(col)) & ~_missing(rows[col]) & ~within[at, j]
            if hit.any():
                added[at[hit], j] = [f"{col.removeprefix(prefix)}={v}" for v in np.array(_shorts(rows[col]))[hit]]
    texts = [", ".join(x for x in row if x) for row in added] if columns else [""] * len(runs)
    label = pd.Series([f"{f} {t}" if t else f for f, t in zip(family, texts, strict=True)], index=runs.index,
                      dtype=object)
    return family, label


def planned_runs(spec: dict[str, Any] | None) -> int | None:
    """How many runs a study's stored specification expands into (``Study.size``: cases x points x samples or
    replicates, without expanding them); None without a spec, or for one this package no longer reads."""
    if not spec:
        return None
    try:
        return Study.model_validate(spec).size
    except ValidationError:
        return None


def runs_text(n: int, planned: int | None) -> str:
    """'40 runs', or '16 of 40 runs' for a study whose runs are not all in the store (still being written)."""
    return f"{n} of {planned} runs" if planned is not None and n != planned else f"{n} runs"


@dataclass
class Context:
    """What every section reads: the enriched index, the cached source, where figures go."""

    source: CachedSource
    runs: pd.DataFrame
    fig_dir: Path
    figures: list[str] = field(default_factory=list)  # every figure stem asked for
    drawing: Drawing | None = None  # draws each figure asked for while the sections are built (render.Drawing)
    specs: dict[str, dict] = field(default_factory=dict)  # study -> its stored specification, if any
    compute_floors: bool = False  # optimise the least-torque floors of a setting that has no stored study (minutes)
    _structures: dict[str, Structure] = field(default_factory=dict, repr=False)
    _studies: dict[str, pd.DataFrame] = field(default_factory=dict, repr=False)
    _styles: dict[str, dict[str, CaseStyle]] = field(default_factory=dict, repr=False)

    def structure(self, name: str) -> Structure:
        """What study ``name`` varies (``structure.infer_structure`` of its rows), computed once."""
        if name not in self._structures:
            self._structures[name] = infer_structure(self.study(name), self.specs.get(name))
        return self._structures[name]

    def styles(self, name: str) -> dict[str, CaseStyle]:
        """case -> colour, dash and marker of study ``name``'s cases, the same in each of its figures
        (``catalog.case_styles`` of all its rows, computed once)."""
        if name not in self._styles:
            self._styles[name] = case_styles(self.study(name))
        return self._styles[name]

    def runs_text(self, name: str) -> str:
        """'40 runs' of study ``name``, or '16 of 40 runs' while ``tsm run`` is still writing it."""
        return runs_text(len(self.study(name)), planned_runs(self.specs.get(name)))

    def figure(self, stem: str, draw: Callable[..., Any], *args: Any, **kwargs: Any) -> str:
        """Ask for the figure ``draw(*args, **kwargs)`` (a module-level function of plain data) as ``stem.png``;
        return that name. It is drawn while the sections go on, and only if its inputs changed (``render.Drawing``).
        """
        if stem in self.figures:
            raise ValueError(f"two figures of the report are called {stem!r}")
        if self.drawing is None:
            raise RuntimeError(f"figure {stem!r}: this Context was made without a drawing (Context.from_source)")
        self.figures.append(stem)
        self.drawing.submit(FigureJob(stem, draw, args, kwargs))
        return f"{stem}.png"

    @classmethod
    def from_source(cls, source: RunSource, fig_dir: Path, studies: list[str] | None = None,
                    drawing: Drawing | None = None, compute_floors: bool = False) -> Context:
        cached = source if isinstance(source, CachedSource) else CachedSource(source)
        idx = cached.index()
        if studies is not None:
            idx = idx[idx["study"].isin(studies)]
        runs = pd.concat([idx, derived_columns(idx)], axis=1)
        return cls(cached, runs.reset_index(drop=True), fig_dir, specs=cached.study_specs(), drawing=drawing,
                   compute_floors=compute_floors)

    def study(self, name: str) -> pd.DataFrame:
        """Rows of one study, in the paper's controller order (computed once; do not modify it in place)."""
        if name not in self._studies:
            df = self.runs[self.runs["study"] == name]
            self._studies[name] = df.sort_values(["order", "label", "case"], kind="stable") if len(df) else df
        return self._studies[name]

    def studies(self) -> list[str]:
        return sorted(set(self.runs["study"]))

    def representative(self, study: str, label: str) -> pd.Series | None:
        """The run of ``label`` in ``study``: a complete one if any, then the lowest seed."""
        df = self.study(study)
        keys = df.loc[df["label"] == label, ["status", "simulation.seed", "run_id"]]  # sort a narrow frame
        if not len(keys):
            return None
        keys = keys.assign(_bad=~keys["status"].isin(["ok", "diverged"])).sort_values(["_bad", "simulation.seed",
                                                                                        "run_id"])
        return df.loc[keys.index[0]]

    def ts(self, run_id: str, series: tuple[str, ...] | None = None) -> pd.DataFrame:
        """The run's recorded series (``series``: only these of ``config.series.SERIES``)."""
        return self.source.timeseries(run_id) if series is None else self.source.timeseries(run_id, series)

    def diag(self, run_id: str) -> pd.DataFrame:
        return self.source.diagnostics(run_id)

    def floor(self, run_id: str) -> pd.DataFrame:
        return self.source.floor(run_id)
