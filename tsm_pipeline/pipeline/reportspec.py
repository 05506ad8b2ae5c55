"""The ``report:`` block of a study: extra figures, checked against the study's own index columns.

A study may declare figures beyond the ones its report section draws from its structure::

    report:
      - {x: controller.lambda_0, y: metrics.torque_norm_l2, by: case, kind: line, logx: true}
      - {x: controller.lambda_0, y: controller.lambda_1, z: metrics.max_abs_ee, kind: heatmap}
      - {y: metrics.max_abs_ee, x: case, kind: box}
      - {y: ee_norm, kind: timeseries, logy: true}

Columns are named as in the run index (``ResultStore.index()``, ``tsm ls --list-columns``):
``metrics.<name>``, flattened configuration fields (``uncertainty.X_hat[0]``), ``case``,
``replicate``. A ``timeseries`` figure plots a recorded series column (``e1``, ``v_peak``, ...; the
columns of ``SimulationResult.to_frame()``) or a norm (``TIMESERIES_NORMS``) against t.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..config.schemas import RunConfig
from ..config.series import SERIES
from ..store.table import META_FIELDS, METRIC_COLUMNS, flatten

# Norms a timeseries figure can plot: name -> (the series columns it is the Euclidean norm of, label, unit).
TIMESERIES_NORMS = {
    "ee_norm": (("e1", "e2"), "||e^e||", "m"),
    "v_norm": (("v1", "v2", "v3"), "||v|| (sampled)", "N m"),
    "e_hat_norm": (("e_hat1", "e_hat2", "e_hat3"), "||e_hat||", ""),
    "s_norm": (("s1", "s2", "s3"), "||s||", ""),
}
SERIES_COLUMNS = tuple(c for s in SERIES[1:] for c in s.columns)
RUN_COLUMNS = ("run_id", "study", "case", "replicate", *META_FIELDS)


class FigureSpec(BaseModel):
    """One extra figure of a study's report section."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    kind: Literal["line", "scatter", "heatmap", "box", "timeseries"] = Field(
        "line", description="line: mean and 95 % Student-t interval of y at each x, one line per value of "
        "'by'; scatter: every run; heatmap: the mean of z over the (x, y) grid; box: y per value of x; "
        "timeseries: a recorded series y against t, one line per run")
    x: str | None = Field(None, description="index column on the x axis (line, scatter, heatmap; box: the groups; "
                          "timeseries: omit, t is the x axis)")
    y: str = Field(description="index column on the y axis (a metric, e.g. metrics.torque_norm_l2); heatmap: the "
                   "second axis; timeseries: a series column such as e1 or a norm such as ee_norm")
    z: str | None = Field(None, description="heatmap only: the index column shown as colour")
    by: str | None = Field(None, description="index column whose values get one line (or panel) each, e.g. case")
    logx: bool = Field(False, description="logarithmic x axis")
    logy: bool = Field(False, description="logarithmic y axis")
    title: str = Field("", description="title of the figure (default: y against x)")

    @model_validator(mode="after")
    def _shape(self) -> FigureSpec:
        if self.kind in ("line", "scatter", "heatmap") and self.x is None:
            raise ValueError(f"a {self.kind} figure needs x: the index column of its x axis")
        if self.kind == "heatmap" and self.z is None:
            raise ValueError("a heatmap needs z: the index column shown as colour (x and y are its axes)")
        if self.kind != "heatmap" and self.z is not None:
            raise ValueError(f"z is for heatmaps only; a {self.kind} figure plots y")
        if self.kind == "timeseries" and self.x not in (None, "t"):
            raise ValueError(f"a timeseries figure plots against t: drop x: {self.x!r}")
        return self

    def columns(self) -> dict[str, str]:
        """role -> index column this figure reads (x, y, z, by as set)."""
        roles = {"x": self.x, "y": self.y, "z": self.z, "by": self.by}
        if self.kind == "timeseries":
            roles.pop("y")
            roles.pop("x")
        return {role: col for role, col in roles.items() if col is not None}


def study_columns(configs: Iterable[RunConfig]) -> dict[str, bool]:
    """The index columns of a study's runs -> whether they hold numbers (as ``ResultStore.index()`` names them)."""
    out = dict.fromkeys(RUN_COLUMNS, False) | {"replicate": True, "t_stop": True} | dict.fromkeys(METRIC_COLUMNS, True)
    for config in configs:
        for name, value in flatten(config.model_dump(mode="json")).items():
            numeric = isinstance(value, int | float) and not isinstance(value, bool)
            out[name] = out.get(name, numeric) or numeric
    return out


def _unknown(where: str, name: str, known: Iterable[str], what: str) -> str:
    hint = difflib.get_close_matches(name, list(known), n=3, cutoff=0.6)
    maybe = f" Did you mean {' or '.join(repr(h) for h in hint)}?" if hint else ""
    return f"{where} = {name!r} is not {what}.{maybe}"


def check_report(figures: list[FigureSpec], configs: Iterable[RunConfig]) -> list[str]:
    """One message per figure field that names no column of the study's runs (``configs``), with did-you-mean,
    or that should hold numbers and does not."""
    columns = study_columns(configs)
    errors = []
    for i, fig in enumerate(figures):
        for role, col in fig.columns().items():
            where = f"report[{i}].{role}"
            if col not in columns:
                errors.append(_unknown(where, col, columns, "a column of this study's runs (metrics are "
                                       "metrics.<name>, vector elements name[i]; `tsm ls --list-columns` lists them)"))
            elif (role == "z" or (role == "y" and fig.kind != "heatmap")) and not columns[col]:
                errors.append(f"{where} = {col!r} does not hold numbers; put a metric or a numeric field there")
        if fig.kind == "timeseries" and fig.y not in SERIES_COLUMNS and fig.y not in TIMESERIES_NORMS:
            errors.append(_unknown(f"report[{i}].y", fig.y, [*SERIES_COLUMNS, *TIMESERIES_NORMS],
                                   f"a recorded series ({', '.join(SERIES_COLUMNS[:6])}, ...) or a norm "
                                   f"({', '.join(TIMESERIES_NORMS)})"))
    return errors
