"""The result of one simulated run: its recorded series (``config.series.SERIES``), status and metrics."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from ..config.series import SERIES
from . import metrics as mx
from .contract import frame

if TYPE_CHECKING:
    from ..config.schemas import RunConfig


@dataclass(frozen=True)
class SimulationResult:
    """Recorded time series of a run, sampled every ``simulation.record_period``, with its status.

    ``series`` holds one array per series of ``config.series.SERIES`` (t, q, qd, v, e, e_hat, s, A, v_peak, cum,
    v_cmd), which declares what each is, its columns and units; each reads as an attribute (``result.q``), and
    ``replace`` swaps some of them. Arrays are (N,) for a scalar series and (N, k) otherwise, N samples: k is one
    per joint for q, qd, v and v_cmd, 3 for e (e^e_1, e^e_2, e^a) and cum, and the controller's dimension for
    e_hat (3 for the extended task, 2 otherwise) and s. ``status`` is "ok" or "diverged", ``reason`` says why,
    ``t_stop`` [s] is when the run ended.
    """

    config: RunConfig
    series: Mapping[str, np.ndarray]
    status: str
    reason: str | None
    t_stop: float
    wall_time: float
    steps: int
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __getattr__(self, name: str) -> np.ndarray:
        series = self.__dict__.get("series", {})
        if name in series:
            return series[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def replace(self, **arrays: np.ndarray) -> SimulationResult:
        """This result with the series named in ``arrays`` replaced (a test's doctored run, a stored run's slice)."""
        unknown = set(arrays) - set(self.series)
        if unknown:
            raise KeyError(f"no recorded series {sorted(unknown)}; the series are {', '.join(self.series)}")
        return SimulationResult(self.config, {**self.series, **arrays}, self.status, self.reason, self.t_stop,
                                self.wall_time, self.steps)

    @property
    def e_e(self) -> np.ndarray:
        """(N, 2) end-effector position error e^e [m]."""
        return self.e[:, :2]

    @property
    def e_a(self) -> np.ndarray:
        """(N,) task error e^a = N dA/dq."""
        return self.e[:, 2]

    @property
    def us_per_step(self) -> float:
        """Wall time per control step [microseconds]."""
        return 1e6 * self.wall_time / max(self.steps, 1)

    def to_frame(self) -> pd.DataFrame:
        """The recorded series as a DataFrame indexed by t [s], columns labelled by ``SERIES``.

        Columns: q1..qn, qd1..qdn, v1..vn, e1..e3, e_hat1.., s1.., A, v_peak, cum_v, cum_v2, cum_tv,
        v_cmd1..v_cmdn for n joints (``ResultStore.timeseries`` returns the same columns).
        """
        arrays = {s.name: self.series[s.name] for s in SERIES[1:]}
        columns = {s.name: s.layout(1 if a.ndim == 1 else a.shape[1], self.config.controller.kind)[0]
                   for s, a in zip(SERIES[1:], arrays.values(), strict=True)}
        return frame(self.t, arrays, columns)

    def metrics(self, torque_window: tuple[float, float] | None = None, error_window: tuple[float, float] | None = None,
                threshold: float | None = None) -> dict[str, float]:
        """The scalar metrics of ``metrics.METRICS``: both torque-norm readings, max errors, settling time,
        chattering, peak torque, mean A; for an arm with position limits (a URDF arm) also the joint-limit margin
        of ``contract.LIMIT_METRICS``.

        Windows [s] and the settling threshold [m] default to the run's ``config.evaluation`` (the paper's
        [1, 9], [5, 9] and 1e-3 unless the run sets them).
        """
        m = self.config.evaluation
        out = mx.run_metrics(self.t, self.e, self.A, self.v_peak, self.cum, torque_window or m.torque_window,
                             error_window or m.error_window, m.settling_threshold if threshold is None else threshold,
                             self.config.task_dimensions)
        limits = getattr(self.config.robot, "position_limits", None)  # a URDF arm's (contract.LIMIT_METRICS)
        if limits is not None:
            out["joint_limit_margin"] = mx.joint_limit_margin(self.q, *limits)
        return out

    def diagnostics(self) -> dict[str, np.ndarray]:
        """Theorem 1's assumptions along the motion (see ``diagnostics.assumption_diagnostics``)."""
        if "diag" not in self._cache:
            from .diagnostics import assumption_diagnostics  # here: reading results imports no numba

            self._cache["diag"] = assumption_diagnostics(self.config, self.t, self.q, self.qd)
        return self._cache["diag"]
