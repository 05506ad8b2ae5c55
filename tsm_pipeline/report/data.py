"""All access to the result store, behind one small adapter, with the store's own names.

This is the only module of the report that knows how runs are stored. Nothing is renamed: the
report reads

- ``index()``: ``ResultStore.index()``, one row per run and study membership: ``run_id``, ``study``,
  ``case``, ``status``, ``reason``, ..., the flattened configuration (``controller.kind``,
  ``simulation.dt``, ...) and ``metrics.<name>`` for every metric of the recorded-data contract
  (``sim.metrics.METRICS``, ``sim.contract.FLOOR_METRICS``; NaN where a run has none);
- ``timeseries(run_id)``: ``ResultStore.timeseries()``, the columns of ``SimulationResult.to_frame()``;
- ``diagnostics(run_id)``: indexed by t, the names of ``sim.contract.DIAGNOSTICS``;

plus ``study_specs()``, each study's specification as ``tsm run`` stored it (its description and
``report:`` block), and ``config(run_id)``, read only to recompute what a run lacks (its diagnostics) or what depends
on its model (``floor(run_id)``: the A-optimal perfect tracker's ``TorqueFloor.to_frame()``, tau1..tau3).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol, TypeVar

import numpy as np
import pandas as pd

from ..config.schemas import Evaluation, RunConfig
from ..config.series import SERIES
from ..sim.contract import FLOOR_TORQUE, floor_key
from ..store import META_FIELDS, METRIC_COLUMNS, ResultStore, SeriesNotStored, StoreError, flatten

_COLUMNS = {s.name: s.columns for s in (*SERIES, FLOOR_TORQUE)}


class RunSource(Protocol):
    """What the report reads about the runs (see the module docstring for the shapes)."""

    path: str

    def index(self) -> pd.DataFrame: ...

    def timeseries(self, run_id: str, series: tuple[str, ...] | None = None) -> pd.DataFrame: ...

    def diagnostics(self, run_id: str) -> pd.DataFrame: ...

    def config(self, run_id: str) -> RunConfig: ...

    def floor(self, run_id: str) -> pd.DataFrame: ...

    def study_specs(self) -> dict[str, dict[str, Any]]: ...


def group(ts: pd.DataFrame, name: str) -> np.ndarray:
    """(N, k) array of the components of the series ``name`` (``SERIES``, or the floor's ``tau``) in a frame."""
    return ts[[c for c in _COLUMNS[name] if c in ts.columns]].to_numpy(float)


T = TypeVar("T")


def unless_unstored(what: str, build: Callable[[], T]) -> T | str:
    """``build()``, or a note saying that ``what`` is skipped because a run's ``recording`` option left out the
    series it needs (``SeriesNotStored``: a metrics-only Monte Carlo has no time series to draw)."""
    try:
        return build()
    except SeriesNotStored as exc:
        return f"*{what} skipped: its series are not stored.* {exc}."


# The metric windows of a run stored before RunConfig had them (issue 9): the paper's (its defaults then).
WINDOW_COLUMNS = flatten(Evaluation().model_dump(mode="json"), "evaluation.")


def complete_index(idx: pd.DataFrame) -> pd.DataFrame:
    """The index with every run column of ``store.index_row`` and every metric of the contract present
    (missing where no run has it, e.g. in a store that lists study members but holds no run yet), and
    every run's metric windows (the paper's where a run predates the ``evaluation`` section)."""
    missing = [c for c in (*META_FIELDS, *METRIC_COLUMNS) if c not in idx.columns]
    if missing:  # one frame of them, not a column at a time (pandas warns of a fragmented frame)
        idx = pd.concat([idx, pd.DataFrame(np.nan, index=idx.index, columns=missing)], axis=1)
    present = {c: idx[c].fillna(v) for c, v in WINDOW_COLUMNS.items() if c in idx}
    absent = {c: v for c, v in WINDOW_COLUMNS.items() if c not in idx}
    idx = idx.copy().assign(**present) if present else idx  # columns keep their place in the index
    return pd.concat([idx, pd.DataFrame(absent, index=idx.index)], axis=1) if absent else idx


def diagnostics_from_series(cfg: RunConfig, ts: pd.DataFrame) -> pd.DataFrame:
    """Theorem 1's diagnostics recomputed from the recorded motion (pure post-processing, no simulation)."""
    from ..sim.diagnostics import assumption_diagnostics  # here: a report that needs none imports no numba

    t = ts.index.to_numpy(float)
    diag = assumption_diagnostics(cfg, t, group(ts, "q"), group(ts, "qd"))
    return pd.DataFrame(diag, index=pd.Index(t, name="t"))


_FLOORS: dict[str, pd.DataFrame] = {}


def floor_series(cfg: RunConfig, cache_dir: Path | None = None) -> pd.DataFrame:
    """The A-optimal perfect tracker's torque tau*(t) of a run's robot and trajectory (inverse dynamics, not a
    simulation).

    Cached on what it depends on (``floor_key``: robot, friction, objective, trajectory, recording grid),
    in memory and, with ``cache_dir``, on disk (``floor-<sha256 of the key>.npz``): computing the first one
    imports numba and loads the compiled floor (about 1 s), and every rebuild of a report needs them again.
    """
    key = floor_key(cfg)
    if key not in _FLOORS:
        if len(_FLOORS) > 32:
            _FLOORS.clear()
        _FLOORS[key] = _disk_cached(key, cache_dir, lambda: _compute_floor(cfg))
    return _FLOORS[key]


def _compute_floor(cfg: RunConfig) -> pd.DataFrame:
    from ..sim.floor import torque_floor  # here: a report whose floors are cached imports no numba

    return torque_floor(cfg).to_frame()


def _disk_cached(key: str, cache_dir: Path | None, compute) -> pd.DataFrame:
    """``compute()`` (a frame indexed by t), or its copy saved under ``cache_dir`` for the same ``key``."""
    if cache_dir is None:
        return compute()
    path = cache_dir / f"floor-{hashlib.sha256(key.encode()).hexdigest()[:20]}.npz"
    with contextlib.suppress(OSError, ValueError, KeyError):
        with np.load(path, allow_pickle=False) as z:
            if str(z["key"]) == key:
                return pd.DataFrame(z["values"], index=pd.Index(z["t"], name="t"), columns=list(z["columns"]))
    frame = compute()
    cache_dir.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, key=key, t=frame.index.to_numpy(float), values=frame.to_numpy(float),
             columns=np.array(frame.columns, dtype=str))
    os.replace(tmp, path)
    return frame


class EmptySource:
    """A store that does not exist yet: no runs."""

    def __init__(self, path: str):
        self.path = path

    def index(self) -> pd.DataFrame:
        return complete_index(pd.DataFrame(columns=["run_id", "study", "case", "status"]))

    def timeseries(self, run_id: str, series: tuple[str, ...] | None = None) -> pd.DataFrame:
        raise KeyError(run_id)

    def diagnostics(self, run_id: str) -> pd.DataFrame:
        raise KeyError(run_id)

    def config(self, run_id: str) -> RunConfig:
        raise KeyError(run_id)

    def floor(self, run_id: str) -> pd.DataFrame:
        raise KeyError(run_id)

    def study_specs(self) -> dict[str, dict[str, Any]]:
        return {}


class StoreSource:
    """The HDF5 result store of ``tsm run`` (``tsm_pipeline.store.ResultStore``), read only."""

    def __init__(self, store: str | Path | Any, cache_dir: Path | None = None):
        self._store = store if isinstance(store, ResultStore) else ResultStore(store)
        self.path = str(self._store.path)
        self.cache_dir = cache_dir  # where the perfect tracker's torque is kept between builds (None: memory only)

    def index(self) -> pd.DataFrame:
        return complete_index(self._store.index())

    def timeseries(self, run_id: str, series: tuple[str, ...] | None = None) -> pd.DataFrame:
        return self._store.timeseries(run_id, series)

    def diagnostics(self, run_id: str) -> pd.DataFrame:
        try:  # stored per run by the runner
            df = self._store.diagnostics(run_id)
        except StoreError:  # the runner could not compute them: recompute from the stored motion
            df = None
        if df is not None and len(df):
            return df
        return diagnostics_from_series(self.config(run_id), self.timeseries(run_id, ("q", "qd")))

    def config(self, run_id: str) -> RunConfig:
        return self._store.config(run_id)

    def floor(self, run_id: str) -> pd.DataFrame:
        return floor_series(self.config(run_id), self.cache_dir)

    def study_specs(self) -> dict[str, dict[str, Any]]:
        return self._store.study_specs()


class CachedSource:
    """Memoises a source's per-run reads (figures and tables read the same runs several times)."""

    def __init__(self, source: RunSource):
        self._src = source
        self.path = source.path
        self._index: pd.DataFrame | None = None
        self.timeseries = functools.lru_cache(maxsize=64)(source.timeseries)
        self.diagnostics = functools.lru_cache(maxsize=32)(source.diagnostics)
        self.config = functools.lru_cache(maxsize=None)(source.config)
        self.floor = functools.lru_cache(maxsize=8)(source.floor)
        self.study_specs = getattr(source, "study_specs", dict)  # a source without stored specs has none
        self.cache_dir = getattr(source, "cache_dir", None)  # what is kept between builds (the floors' checks)

    def index(self) -> pd.DataFrame:
        if self._index is None:
            self._index = self._src.index()
        return self._index.copy()


def open_source(store_path: str | Path | Any, cache_dir: Path | None = None) -> RunSource:
    """The store at ``store_path`` (a path or a ``ResultStore``) for reading; empty if the file does not exist.
    ``cache_dir`` keeps what is costly to recompute (the perfect tracker's torque) between reports."""
    path = Path(getattr(store_path, "path", store_path))
    if not path.exists():
        return EmptySource(str(path))
    return StoreSource(store_path, cache_dir)
