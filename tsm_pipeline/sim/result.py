"""The result of one simulated run, and the series it records (``SERIES``, the recorded-data contract)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from . import metrics as mx
from .contract import Series, frame

if TYPE_CHECKING:
    from ..config.schemas import RunConfig

# Every recorded series, in the order of ``to_frame()``'s columns. The store writes each as a dataset
# of this name with these column labels and units (HDF5 attributes); the report reads these labels.
SERIES = (
    Series("t", ("t",), ("s",), "time of the sample; the index of to_frame()"),
    Series("q", ("q1", "q2", "q3"), ("rad",) * 3, "true joint positions q"),
    Series("qd", ("qd1", "qd2", "qd3"), ("rad/s",) * 3, "true joint velocities qd"),
    Series("v", ("v1", "v2", "v3"), ("N m",) * 3,
           "control torque v applied from t on (zero-order hold), after the hardware's delay and saturation"),
    Series("e", ("e1", "e2", "e3"), ("m", "m", "1/rad"),
           "true task error (e^e_1, e^e_2, e^a), e^a = N dA/dq with the chosen N (1/rad for the unit-vector N)"),
    Series("e_hat", ("e_hat1", "e_hat2", "e_hat3"), ("m", "m", "1/rad"),
           "the task error the controller used (measured, or the differentiator's z_0); "
           "for the baseline (4.5) the e^e it computes from q"),
    Series("s", ("s1", "s2", "s3"), ("m/s", "m/s", "1/(rad s)"),
           "the sliding variable s of (3.10); for the baseline (4.5) its filtered error r = qd_r - qd [rad/s]; "
           "for the task-space baselines the e^e-dot they used (exact, or the differentiator's z_1)",
           units_by_controller={"zergeroglu": ("rad/s",) * 3}),
    Series("A", ("A",), ("1",), "the objective A(q) of (2.9)"),
    Series("v_peak", ("v_peak",), ("N m",), "max ||v|| at the control rate since the previous sample"),
    Series("cum", ("cum_v", "cum_v2", "cum_tv"), ("N m s", "N^2 m^2 s", "N m"),
           "running int_0^t ||v|| dt, int_0^t ||v||^2 dt and total variation sum ||v_k - v_(k-1)|| of v, "
           "at the control rate"),
    Series("v_cmd", ("v_cmd1", "v_cmd2", "v_cmd3"), ("N m",) * 3,
           "torque the controller commanded from the sample at t; equals v without hardware effects (issue 12)"),
)


@dataclass(frozen=True)
class SimulationResult:
    """Recorded time series of a run, sampled every ``simulation.record_period``.

    N is the number of samples, e_dim 3 for the extended task (TSM with objective) and 2 otherwise.

    Attributes
    ----------
    t : (N,) time [s]
    q, qd : (N, 3) true joint positions [rad] and velocities [rad/s]
    v : (N, 3) torque applied from t on (zero-order hold), after the hardware's delay and saturation [N m]
    e : (N, 3) true task error (e^e_1, e^e_2 [m], e^a), e^a = N dA/dq with the chosen N
    e_hat : (N, e_dim) the task error the controller used (measured, or the differentiator's z0);
        for the baseline (4.5), the e^e it computes from q
    s : (N, s_dim) the sliding variable s of (3.10), or the filtered error r of (4.5) (3 columns), or
        the e^e-dot that the task-space baselines used (2 columns)
    A : (N,) objective A(q) of (2.9)
    v_peak : (N,) max ||v|| at the control rate since the previous sample [N m]
    cum : (N, 3) running int ||v|| dt, int ||v||^2 dt and total variation of v, at the control rate
    v_cmd : (N, 3) torque the controller commanded from the sample at t [N m]; equals v without hardware effects
    status : "ok" or "diverged"; reason says why; t_stop is when the run ended [s]

    ``SERIES`` declares each array's column labels and units; ``to_frame()`` uses them.
    """

    config: RunConfig
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    v: np.ndarray
    e: np.ndarray
    e_hat: np.ndarray
    s: np.ndarray
    A: np.ndarray
    v_peak: np.ndarray
    cum: np.ndarray
    v_cmd: np.ndarray
    status: str
    reason: str | None
    t_stop: float
    wall_time: float
    steps: int
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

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

        Columns: q1..q3, qd1..qd3, v1..v3, e1..e3, e_hat1.., s1.., A, v_peak, cum_v, cum_v2, cum_tv,
        v_cmd1..v_cmd3 (``ResultStore.timeseries`` returns the same columns).
        """
        return frame(self.t, {s.name: getattr(self, s.name) for s in SERIES[1:]}, {s.name: s.columns for s in SERIES})

    def metrics(self, torque_window: tuple[float, float] | None = None, error_window: tuple[float, float] | None = None,
                threshold: float | None = None) -> dict[str, float]:
        """The scalar metrics of ``metrics.METRICS``: both torque-norm readings, max errors, settling time,
        chattering, peak torque, mean A.

        Windows [s] and the settling threshold [m] default to the run's ``config.evaluation`` (the paper's
        [1, 9], [5, 9] and 1e-3 unless the run sets them).
        """
        m = self.config.evaluation
        return mx.run_metrics(self.t, self.e, self.A, self.v_peak, self.cum, torque_window or m.torque_window,
                              error_window or m.error_window, m.settling_threshold if threshold is None else threshold)

    def diagnostics(self) -> dict[str, np.ndarray]:
        """Theorem 1's assumptions along the motion (see ``diagnostics.assumption_diagnostics``)."""
        if "diag" not in self._cache:
            from .diagnostics import assumption_diagnostics  # here: reading results imports no numba

            self._cache["diag"] = assumption_diagnostics(self.config, self.t, self.q, self.qd)
        return self._cache["diag"]
