"""The recorded-data contract: how a run's series and scalars are named, labelled and measured.

The result (``config.series.SERIES``), the metrics (``metrics.METRICS``), the torque floor (``FLOOR_TORQUE``,
``FLOOR_METRICS`` below) and the diagnostics (``DIAGNOSTICS`` below) each declare their names once with
these types; the store writes every dataset with those names, column labels and units as HDF5 attributes,
and the report reads the same names back. Nothing renames them. The floor's and the diagnostics'
declarations live here, not beside their kernels, so the store and the report read them without
importing numba and the compiled core.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..config.identity import keyed_dump
from ..config.schemas import RunConfig, as_config
from ..config.series import Series
from ..config.units import DJ_UNIT, J_UNIT, JMJ_UNIT


@dataclass(frozen=True)
class Quantity:
    """A scalar result of a run: its name, unit and what it is."""

    name: str
    unit: str
    description: str


def by_name(items: tuple[Series, ...] | tuple[Quantity, ...]) -> dict:
    """name -> declaration."""
    return {item.name: item for item in items}


def width(arr: np.ndarray) -> int:
    """Components of a recorded array: 1 for (N,), k for (N, k)."""
    return 1 if arr.ndim == 1 else arr.shape[1]


def frame(t: np.ndarray, arrays: Mapping[str, np.ndarray], columns: Mapping[str, tuple[str, ...]]) -> pd.DataFrame:
    """A DataFrame indexed by t [s] with each array's components under ``columns[name]``."""
    cols: dict[str, np.ndarray] = {}
    for name, arr in arrays.items():
        arr = np.asarray(arr)
        labels = columns[name]
        if arr.ndim == 1:
            cols[labels[0]] = arr
        else:
            cols.update({label: arr[:, i] for i, label in enumerate(labels[: arr.shape[1]])})
    return pd.DataFrame(cols, index=pd.Index(np.asarray(t, float), name="t"))


# --- the diagnostics (``diagnostics.assumption_diagnostics`` computes them) ------------------------------------


def _diag(name: str, unit: str, description: str) -> Series:
    return Series(name, (name,), (unit,), description)


_J, _DJ, _JMJ = J_UNIT, DJ_UNIT, JMJ_UNIT  # declared with the bounds c3, c5, a that bound them

# The per-sample diagnostics ``assumption_diagnostics`` returns, on the recording grid.
DIAGNOSTICS = (
    _diag("norm_J", _J, "||J||_F of the true task Jacobian"),
    _diag("norm_J_bound", _J, "c3 + c4 ||q - q_rest||, its bound in (2.15)"),
    _diag("norm_dJ", _DJ, "||dJ/dq||_F of the true task Jacobian"),
    _diag("norm_dJ_bound", _DJ, "c5 + c6 ||q - q_rest||, its bound in (2.15)"),
    _diag("norm_Minv", "1/(kg m^2)", "||M^-1||_F of the true plant"),
    _diag("Lambda_max", "1/(kg m^2)", "Lambda_max, its bound in (2.13)"),
    _diag("lambda_min", _JMJ, "lambda_min(J_hat M^-1 J_hat^T)"),
    _diag("a", _JMJ, "a, its lower bound in (3.3)"),
    _diag("norm_J_err", _J, "||J_hat - J||_F"),
    _diag("norm_J_err_bound", _J, "a delta / (Lambda_max ||J||_F), its bound in (3.4), delta = 1 - 1/c"),
    _diag("norm_D", "N m", "||D|| of the true friction (2.3)"),
    _diag("alpha0", "N m", "alpha_0 of (2.4), its bound in (2.2)"),
    _diag("det_J", "m^2/rad^4", "det J of the true extended Jacobian (0: singular)"),
)


# --- the A-optimal perfect tracker's outputs (``floor.torque_floor`` computes them) -----------------------------

FLOOR_TORQUE = Series("tau", ("tau1", "tau2", "tau3"), ("N m",) * 3,
                      "torque tau* of the A-optimal perfect tracker (e = 0, e^a = 0), Eq. (2.1)")

# Metrics of the A-optimal perfect tracker, stored beside a run's metrics (it depends on the run's robot and
# trajectory). Named floor_* since before issue 20: it is no lower bound (a tracker on another self-motion can need
# less, sim.least_torque), but the names stay so that every stored index reads as before.
FLOOR_METRICS = (
    Quantity("floor_torque_norm_integral", "N m s", "the torque_norm_integral of the A-optimal perfect tracker tau*"),
    Quantity("floor_torque_norm_l2", "N m s^1/2", "the torque_norm_l2 of the A-optimal perfect tracker tau*"),
    Quantity("floor_peak_torque", "N m", "max ||tau*|| of the A-optimal perfect tracker over the run"),
)


# --- Theorem 1's bounds of a run with ``uncertainty.bounds: computed`` (``bounds_estimate.config_bounds``) -----------

# Stored beside its metrics (metrics.bounds_* in the index; NaN for a run given its bounds as values, which its
# configuration columns uncertainty.bounds.* hold).
BOUNDS_METRICS = tuple(Quantity(f"bounds_{name}", unit, f"{what}, computed (sim.bounds_estimate)")
                       for name, unit, what in (
    ("a", _JMJ, "a of (3.3), lower bound of lambda_min(J_hat M^-1 J_hat^T)"),
    ("Lambda_max", "1/(kg m^2)", "Lambda_max of (2.13), bound on ||M^-1||_F"),
    ("c1", "kg m^2", "c1 of (2.13), ||C qd|| <= c1 ||qd||^2"),
    ("c2", "N m", "c2 of (2.13), ||G|| <= c2"),
    ("c3", _J, "c3 of (2.15), ||J||_F <= c3 + c4 ||q - q_rest||"),
    ("c4", _DJ, "c4 of (2.15)"),
    ("c5", _DJ, "c5 of (2.15), ||dJ/dq||_F <= c5 + c6 ||q - q_rest||"),
    ("c6", "m/rad^3 (e^e rows), 1/rad^4 (e^a row)", "c6 of (2.15)"),
    ("d0_upper", "N m/rad", "d0 bar of alpha_0 (2.4)"),
    ("d1_upper", "N m s/rad", "d1 bar of alpha_0 (2.4)"),
    ("d2_upper", "N m", "d2 bar of alpha_0 (2.4)"),
    ("d3_upper", "N m", "d3 bar of alpha_0 (2.4)"),
    ("d4_lower", "s^2/rad^2", "d4 (lower) of alpha_0 (2.4)"),
))


# --- the joint-limit margin of an arm with position limits (a URDF arm's, ``robot.position_limits``) -----------------

# Stored beside its metrics (metrics.joint_limit_margin in the index; NaN for an arm without limits).
LIMIT_METRICS = (
    Quantity("joint_limit_margin", "rad", "min over the recorded samples and the joints of the distance of q_i to the "
             "nearer of its position limits (robot.position_limits of a URDF arm); negative beyond a limit"),
)


def floor_key(config: RunConfig | dict) -> str:
    """What the A-optimal perfect tracker depends on (robot, friction, objective, trajectory, recording grid), as a
    cache key."""
    d = keyed_dump(as_config(config))
    sim = d["simulation"]
    return json.dumps([d["robot"], d["uncertainty"]["friction"], d["objective"], d["trajectory"],
                       sim["t_final"], sim["record_period"]], sort_keys=True)
