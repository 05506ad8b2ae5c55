"""Metrics of a simulated run, as pure functions of its recorded arrays.

The torque integrals and the total variation come from running sums the simulator accumulates at
the control rate (``cum``), so they are exact for the zero-order-hold torque; windows are
interpolated on the recording grid. ``METRICS`` declares each metric's name, unit and meaning once
(the store's ``metrics.<name>`` index columns and shard datasets use them).
"""

from __future__ import annotations

import math

import numpy as np

from ..paper import ERROR_WINDOW, TORQUE_WINDOW, TRACKING_TOLERANCE
from .contract import Quantity

# The windows are the run's ``evaluation`` section (RunConfig.evaluation; the paper's by default), so the
# descriptions name the field; the report's headers show each table's window.
METRICS = (
    Quantity("torque_norm_integral", "N m s",
             "(1/2) int ||v|| dt over evaluation.torque_window: the formula printed in Section 4"),
    Quantity("torque_norm_l2", "N m s^1/2",
             "(1/2) sqrt(int ||v||^2 dt) over evaluation.torque_window: the L2 reading of its name"),
    Quantity("max_abs_ee", "m", "max_i |e^e_i| over evaluation.error_window (its position rows on a pose task)"),
    Quantity("max_abs_ea", "1/rad", "max |e^a| over evaluation.error_window (||e^a|| of its r components on an "
             "arm with r > 1)"),
    Quantity("settling_time", "s",
             "first recorded time after which ||e^e|| stays below evaluation.settling_threshold; NaN if it never does"),
    Quantity("chattering_index", "N m/s", "total variation of v per second over evaluation.error_window"),
    Quantity("peak_torque", "N m", "max ||v|| over the run, at the control rate"),
    Quantity("mean_A", "1", "mean of the objective A (2.9) over evaluation.error_window"),
)
# Which window each metric reads (None: the whole run, or the settling threshold).
WINDOW_OF = {"torque_norm_integral": "torque_window", "torque_norm_l2": "torque_window",
             "max_abs_ee": "error_window", "max_abs_ea": "error_window", "chattering_index": "error_window",
             "mean_A": "error_window", "settling_time": None, "peak_torque": None}


def run_metrics(t: np.ndarray, e: np.ndarray, A: np.ndarray, v_peak: np.ndarray, cum: np.ndarray,
                torque_window=TORQUE_WINDOW, error_window=ERROR_WINDOW,
                threshold: float = TRACKING_TOLERANCE, task: tuple[int, int] = (2, 2)) -> dict[str, float]:
    """Every metric of ``METRICS``, in its order, from a run's recorded arrays (shapes of ``SimulationResult``);
    ``task`` = (m, p): e's first m components are e^e, of which the first p are positions
    (``RunConfig.task_dimensions``; the position task of a planar arm by default)."""
    l1, l2 = torque_norms(t, cum, torque_window)
    ee, ea = max_abs_errors(t, e, error_window, task)
    return {
        "torque_norm_integral": l1,
        "torque_norm_l2": l2,
        "max_abs_ee": ee,
        "max_abs_ea": ea,
        "settling_time": settling_time(t, e, threshold, task[1]),
        "chattering_index": chattering_index(t, cum, error_window),
        "peak_torque": peak_torque(v_peak),
        "mean_A": mean_objective(t, A, error_window),
    }


def _covered(t: np.ndarray, window: tuple[float, float]) -> bool:
    return t.size > 0 and t[0] <= window[0] + 1e-12 and t[-1] >= window[1] - 1e-9


def _mask(t: np.ndarray, window: tuple[float, float]) -> np.ndarray:
    return (t >= window[0] - 1e-12) & (t <= window[1] + 1e-9)


def torque_norms(t: np.ndarray, cum: np.ndarray, window=TORQUE_WINDOW) -> tuple[float, float]:
    """Both readings of the paper's torque norm (docs/interpretation.md) over ``window``.

    Returns ((1/2) int ||v|| dt, the formula printed in Section 4, and (1/2) sqrt(int ||v||^2 dt),
    the L2 reading of its name).
    """
    if not _covered(t, window):
        return math.nan, math.nan
    a, b = (np.interp(window, t, cum[:, i]) for i in (0, 1))
    return 0.5 * float(a[1] - a[0]), 0.5 * math.sqrt(max(float(b[1] - b[0]), 0.0))


def max_abs_errors(t: np.ndarray, e: np.ndarray, window=ERROR_WINDOW, task: tuple[int, int] = (2, 2)
                   ) -> tuple[float, float]:
    """(max |e^e_i| of the position rows, max |e^a|) over ``window``; e is (N, m + r) = (e^e, e^a), ``task`` = (m, p)
    (``run_metrics``), and for r > 1 the second is the max of the Euclidean norm ||e^a|| of its r components."""
    if not _covered(t, window):
        return math.nan, math.nan
    m, p = task
    sel = _mask(t, window)
    ea = np.abs(e[sel, m]) if e.shape[1] == m + 1 else np.linalg.norm(e[sel, m:], axis=1)  # r > 1: ||e^a||
    return float(np.abs(e[sel, :p]).max()), float(ea.max())


def settling_time(t: np.ndarray, e: np.ndarray, threshold: float = TRACKING_TOLERANCE, positions: int = 2) -> float:
    """First recorded time after which ||e^e|| of the first ``positions`` (position) rows stays below ``threshold``
    [s]; nan if it never does."""
    above = np.flatnonzero(np.linalg.norm(e[:, :positions], axis=1) >= threshold)
    if above.size == 0:
        return float(t[0]) if t.size else math.nan
    if above[-1] == t.size - 1:
        return math.nan
    return float(t[above[-1] + 1])


def chattering_index(t: np.ndarray, cum: np.ndarray, window=ERROR_WINDOW) -> float:
    """Total variation of v per second over ``window`` [N m/s]: sum_k ||v_k - v_(k-1)|| / duration."""
    if not _covered(t, window):
        return math.nan
    tv = np.interp(window, t, cum[:, 2])
    return float(tv[1] - tv[0]) / (window[1] - window[0])


def peak_torque(v_peak: np.ndarray) -> float:
    """max_t ||v(t)|| over the run, at the control rate [N m]."""
    return float(v_peak.max()) if v_peak.size else math.nan


def joint_limit_margin(q: np.ndarray, lower, upper) -> float:
    """min over the samples and the joints of min(q_i - lower_i, upper_i - q_i) [rad] (``contract.LIMIT_METRICS``);
    q is (N, n), negative where a joint is beyond a limit, NaN without samples."""
    if q.shape[0] == 0:
        return math.nan
    return float(np.minimum(q - np.asarray(lower, float), np.asarray(upper, float) - q).min())


def mean_objective(t: np.ndarray, A: np.ndarray, window=ERROR_WINDOW) -> float:
    """Mean of A over ``window`` (samples are uniform in t)."""
    if not _covered(t, window):
        return math.nan
    return float(A[_mask(t, window)].mean())
