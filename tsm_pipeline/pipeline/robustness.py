"""Robustness values and search objectives, declared as data (issue 23).

A robustness value is ``rho = bound - metric`` for a stored metric whose claim reads "metric <= bound":

- ``rho_track = tolerance - max_i |e^e_i|`` over ``evaluation.error_window`` [m] (Theorem 1's tracking,
  tolerance 1e-3 m as in Section 4);
- ``rho_torque = limit - max_t ||v(t)||`` over the run [N m] (a torque the actuators can give);
- ``rho_chattering = limit - chattering_index`` [N m/s], the chattering margin: how much more total variation
  of v per second over ``evaluation.error_window`` the run may have before it counts as chattering (the paper
  calls (3.23) chattering-free; the limit is the reader's, there is no printed one).

Sign convention (the one of S-TaLiRo and Breach): **rho >= 0, the claim holds in that run, by rho; rho < 0, the
run falsifies it, by |rho|**. A run that did not complete (diverged) falsifies every claim: its rho is -inf.
A search minimises rho; an objective on any other stored metric minimises it (``sense: min``) or maximises it
(``sense: max``), and says nothing about falsification.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..paper import TRACKING_TOLERANCE
from ..sim.contract import FLOOR_METRICS
from ..sim.metrics import METRICS


@dataclass(frozen=True)
class Robustness:
    """rho = bound - metrics.<metric>: the margin by which a run keeps the claim metric <= bound."""

    name: str
    metric: str  # a name of sim.metrics.METRICS
    bound: str  # what the bound is called: tolerance or limit
    unit: str
    default: float | None  # the bound when the objective gives none (None: it must give one)
    meaning: str


ROBUSTNESS = (
    Robustness("rho_track", "max_abs_ee", "tolerance", "m", TRACKING_TOLERANCE,
               "tolerance - max_i |e^e_i| over evaluation.error_window (Theorem 1's tracking, Section 4's 1e-3 m)"),
    Robustness("rho_torque", "peak_torque", "limit", "N m", None, "limit - max ||v|| over the run"),
    Robustness("rho_chattering", "chattering_index", "limit", "N m/s", None,
               "limit - total variation of v per second over evaluation.error_window (the chattering margin)"),
)
BY_NAME = {r.name: r for r in ROBUSTNESS}
STORED_METRICS = tuple(f"metrics.{q.name}" for q in (*METRICS, *FLOOR_METRICS))

# What the optimiser sees for a run that gives no number: a diverged run is the worst case there is (rho = -inf),
# a NaN metric of a completed run (a settling time that never came) or a failed run tells it nothing. Finite,
# because differential evolution's convergence test takes the spread of the population's scores.
WORST_SCORE = -1e9
NO_SCORE = 1e9


def rho(robustness: str, metrics: dict[str, Any], bound: float | None = None, status: str = "ok") -> float:
    """The robustness value ``bound - metrics[metric]`` of a run (module docstring: rho < 0 falsifies);
    -inf for a run that diverged, NaN for a failed run or a missing metric."""
    r = BY_NAME[robustness]
    if status == "diverged":
        return -math.inf
    b = r.default if bound is None else bound
    value = metrics.get(r.metric, math.nan) if status == "ok" else math.nan
    return float(b) - float(value) if b is not None and value is not None else math.nan


class Objective(BaseModel):
    """What a search drives to its worst: a named robustness value (minimised) or a stored metric.

    ``{robustness: rho_track}`` (tolerance 1e-3 m), ``{robustness: rho_torque, bound: 150}``,
    ``{metric: metrics.max_abs_ee, sense: max}``.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    robustness: Literal["rho_track", "rho_torque", "rho_chattering"] | None = Field(
        None, description="a robustness value rho = bound - metric, minimised (rho < 0: the run falsifies the claim)")
    bound: float | None = Field(None, description="the tolerance or limit of the robustness value, in its metric's "
                                "unit: m (rho_track, default 1e-3), N m (rho_torque), N m/s (rho_chattering)")
    metric: str | None = Field(None, description="a stored metric, metrics.<name> (e.g. metrics.max_abs_ee [m]), "
                               "driven to its worst by sense")
    sense: Literal["min", "max"] | None = Field(None, description="with metric: the worst case is its max or min")

    @model_validator(mode="after")
    def _one(self) -> Objective:
        if (self.robustness is None) == (self.metric is None):
            raise ValueError("give either robustness: rho_track | rho_torque | rho_chattering, or metric: "
                             "metrics.<name> with sense: min | max")
        if self.metric is not None:
            if self.metric not in STORED_METRICS:
                raise ValueError(f"objective.metric {self.metric!r} is not a stored metric; the metrics are "
                                 f"{', '.join(STORED_METRICS)}")
            if self.sense is None:
                raise ValueError(f"objective.metric {self.metric}: say which end is the worst case, sense: max "
                                 "(e.g. an error) or sense: min")
            if self.bound is not None:
                raise ValueError("objective.bound belongs to a robustness value; a metric objective has none")
        else:
            if self.sense is not None:
                raise ValueError(f"objective.sense: a robustness value is always minimised (rho < 0 falsifies); "
                                 f"drop sense from {self.robustness}")
            r = BY_NAME[self.robustness]
            if self.bound is None and r.default is None:
                raise ValueError(f"objective {self.robustness} = {r.meaning}: give its {r.bound} as bound "
                                 f"(in {r.unit})")
        return self

    @property
    def falsifies(self) -> bool:
        """True for a robustness value: its negative values falsify a claim."""
        return self.robustness is not None

    @property
    def column(self) -> str:
        """The index column the objective reads."""
        return f"metrics.{BY_NAME[self.robustness].metric}" if self.robustness else str(self.metric)

    @property
    def unit(self) -> str:
        name = self.column.removeprefix("metrics.")
        return next(q.unit for q in (*METRICS, *FLOOR_METRICS) if q.name == name)

    def text(self) -> str:
        """'rho_track = 0.001 m - max_abs_ee', 'max of metrics.max_abs_ee'."""
        if self.robustness:
            r = BY_NAME[self.robustness]
            b = r.default if self.bound is None else self.bound
            return f"{r.name} = {b:g} {r.unit} - {self.column}"
        return f"{self.sense} of {self.metric}"

    def value(self, metrics: dict[str, Any], status: str = "ok") -> float:
        """The reported value of a run: rho, or the metric (NaN if the run gives none)."""
        if self.robustness:
            return rho(self.robustness, metrics, self.bound, status)
        return float(metrics.get(self.column.removeprefix("metrics."), math.nan)) if status == "ok" else math.nan

    def score(self, metrics: dict[str, Any], status: str = "ok") -> float:
        """What the optimiser minimises: rho, the metric (min) or minus the metric (max); ``WORST_SCORE`` for a
        diverged run, ``NO_SCORE`` for a run that gives no number."""
        if status == "diverged":
            return WORST_SCORE
        v = self.value(metrics, status)
        if math.isnan(v):
            return NO_SCORE
        return -v if self.sense == "max" else v
