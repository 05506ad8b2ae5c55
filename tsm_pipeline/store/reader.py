"""The HDF5 result store: immutable run shards under a small catalogue that is replaced atomically.

Layout of a store at ``store/results.h5``::

    store/results.h5               catalogue (never modified in place; replaced by os.replace)
        /index/runs/<column>       one row per run: run_id, status, timings, config.*, metrics.*
        /index/members/<column>    one row per (study, case, replicate) a run belongs to
        /runs/<run_id>             h5py.ExternalLink into the run's shard
        /meta/shards               every shard this catalogue (or an earlier version) referenced
        /meta/studies              JSON: study name -> its specification (grid, zip, cases, report: block)
    store/results.h5.shards/<generation>-<token>.h5   immutable shards, one per commit
        /runs/<run_id>             attrs: config JSON, status, error, traceback, timings, provenance
            t, q, qd, v, e, e_hat, s, A, v_peak, cum, v_cmd    gzip-compressed time series (sim.result.SERIES)
            metrics/<name>         scalar metrics (sim.metrics.METRICS, sim.floor.FLOOR_METRICS)
            diagnostics/<name>     per-sample diagnostics on the same t grid (sim.diagnostics.DIAGNOSTICS)

Every dataset of a shard carries the recorded-data contract as attributes: ``columns`` (the labels
of its components, as in ``SimulationResult.to_frame()``), ``units`` (one per column; ``units`` is a
string for a metric) and ``description``, so a plain h5py reader can interpret a shard.
    store/results.h5.lock          fcntl.flock lock of the single writer

Crash safety: no file that a published catalogue references is ever opened for writing again. A
commit writes a new shard to ``*.partial``, fsyncs and renames it, then writes the complete new
catalogue to a temporary file, fsyncs it and ``os.replace``s it over the old one (atomic on POSIX),
then fsyncs the directory. A kill at any point leaves either the old catalogue or the new one, and
every shard either catalogue references is complete. See docs/pipeline.md.
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pandas as pd

from ..config.schemas import SERIES_NAMES, RunConfig
from ..sim.contract import frame
from ..sim.diagnostics import DIAGNOSTICS
from ..sim.result import SERIES, SimulationResult
from .base import COMPLETE, DEFAULT_STORE, StoreError, _open_catalogue
from .table import Table


class StoreReader:
    """Read access to a result store (``ResultStore`` adds ``writer()`` for the single writer).

    Every read opens the current catalogue once, so a call sees one consistent version even while
    a writer publishes a new one; readers never take the lock.

"""

    def __init__(self, path: str | os.PathLike = DEFAULT_STORE):
        self.path = Path(path)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({str(self.path)!r})"

    def __fspath__(self) -> str:  # a ResultStore can be passed wherever a path is expected
        return str(self.path)

    @property
    def shard_dir(self) -> Path:
        return self.path.with_name(self.path.name + ".shards")

    @property
    def lock_path(self) -> Path:
        return self.path.with_name(self.path.name + ".lock")

    def exists(self) -> bool:
        return self.path.exists()

    @contextlib.contextmanager
    def _catalogue(self):
        f = _open_catalogue(self.path)
        with f:
            yield f

    def check(self) -> None:
        """Raise ``StoreError`` if ``path`` exists but is not a readable tsm result store (no-op if absent)."""
        if self.path.exists() or self.path.is_symlink():
            with self._catalogue():
                pass

    def _tables(self) -> tuple[Table, Table]:
        with self._catalogue() as f:
            return Table.from_h5(f.get("index/runs")), Table.from_h5(f.get("index/members"))

    def runs(self) -> pd.DataFrame:
        """One row per stored run: run_id, status, timings, config columns, ``metrics.*``."""
        runs, _ = self._tables()
        if not runs.columns:  # a catalogue that holds study members but no run yet
            return pd.DataFrame({"run_id": pd.Series([], dtype=object)})
        return runs.to_frame()

    def index(self, study: str | None = None, status: str | None = None) -> pd.DataFrame:
        """One row per run and study membership: run_id, study, case, replicate, then ``runs()``.

        A run shared by two studies (the same resolved configuration) is stored once and listed
        once per study. Columns are typed: float64, int64, bool, object for strings (nullable
        Int64/boolean where a column is missing for some runs, e.g. branch-specific fields).
        """
        runs, members = self._tables()
        rf, mf = runs.to_frame(), members.to_frame()
        if not len(mf) or not len(rf):
            cols = ["run_id", "study", "case", "replicate", *(c for c in rf.columns if c != "run_id")]
            return pd.DataFrame(columns=cols)
        if study is not None:
            mf = mf[mf["study"] == study]
        pos = pd.Index(rf["run_id"]).get_indexer(mf["run_id"])
        keep = pos >= 0
        mf, pos = mf[keep].reset_index(drop=True), pos[keep]
        out = pd.concat([mf, rf.drop(columns="run_id").iloc[pos].reset_index(drop=True)], axis=1)
        if status is not None:
            out = out[out["status"] == status].reset_index(drop=True)
        return out

    def study_specs(self) -> dict[str, dict[str, Any]]:
        """study name -> its specification as ``tsm run`` stored it (``Study.model_dump(mode="json")``);
        empty for a store written before specs were stored, or by hand."""
        with self._catalogue() as f:
            if "meta/studies" not in f:
                return {}
            return {name: json.loads(text) for name, text in json.loads(f["meta/studies"].asstr()[()]).items()}

    def run_ids(self) -> list[str]:
        with self._catalogue() as f:
            return sorted(f["runs"].keys()) if "runs" in f else []

    def statuses(self) -> dict[str, str]:
        """run_id -> status of every stored run."""
        runs, _ = self._tables()
        return dict(zip(runs.column("run_id"), runs.column("status"), strict=True))

    def resolve(self, prefix: str) -> str:
        """The full run id that starts with ``prefix`` (unique prefix)."""
        ids = [rid for rid in self.run_ids() if rid.startswith(prefix)]
        if not ids:
            raise StoreError(f"no run id starts with {prefix!r} in {self.path}")
        if len(ids) > 1:
            raise StoreError(f"{prefix!r} matches {len(ids)} runs ({', '.join(ids[:5])}...); give more characters")
        return ids[0]

    @contextlib.contextmanager
    def _run_group(self, run_id: str):
        with self._catalogue() as f:
            link = f["runs"].get(run_id, getlink=True) if "runs" in f else None
            if link is None:
                raise StoreError(f"run {run_id!r} is not in {self.path}")
            shard = self.path.parent / link.filename
        try:
            g = h5py.File(shard, "r")
        except OSError as exc:
            raise StoreError(f"the shard {link.filename} that holds run {run_id} cannot be opened ({exc}); "
                             "the store was changed outside tsm") from None
        with g:
            yield g[f"runs/{run_id}"]

    def record(self, run_id: str) -> dict[str, Any]:
        """Attributes of a stored run (config JSON, status, error, traceback, timings, provenance)."""
        with self._run_group(run_id) as g:
            out = {k: _attr(v) for k, v in g.attrs.items()}
            out["metrics"] = {k: _attr(v[()]) for k, v in g["metrics"].items()} if "metrics" in g else {}
            out["arrays"] = sorted(k for k in g.keys() if isinstance(g[k], h5py.Dataset))
            out["diagnostics"] = sorted(g["diagnostics"].keys()) if "diagnostics" in g else []
        return out

    def config(self, run_id: str):
        """The resolved RunConfig of a stored run."""
        return RunConfig.model_validate_json(self.record(run_id)["config"])

    def metrics(self, run_id: str) -> dict[str, Any]:
        return self.record(run_id)["metrics"]

    def arrays(self, run_id: str) -> dict[str, np.ndarray]:
        """The stored time series of a run as numpy arrays (shapes of ``SimulationResult``)."""
        with self._run_group(run_id) as g:
            return {s.name: g[s.name][()] for s in SERIES if s.name in g}

    def timeseries(self, run_id: str | Sequence[str], series: Sequence[str] | None = None) -> pd.DataFrame:
        """The time series of a run, or of several runs in long (tidy) form.

        One run id: a frame indexed by t, with the columns of ``SimulationResult.to_frame()``: q1..q3,
        qd1.., v1.., e1..e3, e_hat1.., s1.., A, v_peak, cum_v, cum_v2, cum_tv (labels read from the shard).
        A list of ids: one frame with a row per (run, sample), columns run_id, t, then those columns
        (a run without some series, e.g. a two-column e_hat, has NaN there), ready for ``groupby("run_id")``.
        ``series`` reads only those series of ``sim.result.SERIES`` (e.g. ``("e", "v")``: e1..e3, v1..v3).
        """
        if not isinstance(run_id, str):
            parts = [self.timeseries(rid, series).reset_index().assign(run_id=rid) for rid in run_id]
            if not parts:
                return pd.DataFrame(columns=["run_id", "t"])
            long = pd.concat(parts, ignore_index=True)
            return long[["run_id", "t", *(c for c in long.columns if c not in ("run_id", "t"))]]
        with self._run_group(run_id) as g:
            _require(g, run_id, ("t", *(series or ())))
            if "t" not in g:
                raise StoreError(f"run {run_id} has no time series (status {_attr(g.attrs.get('status'))})")
            return _labelled(g, [s.name for s in SERIES[1:] if series is None or s.name in series])

    def diagnostics(self, run_id: str) -> pd.DataFrame:
        """Per-sample diagnostics of a run indexed by t, columns as in ``sim.diagnostics.DIAGNOSTICS``."""
        with self._run_group(run_id) as g:
            _require(g, run_id, ("t", "diagnostics"))
            if "diagnostics" not in g or "t" not in g:
                raise StoreError(f"run {run_id} has no diagnostics")
            return _labelled(g["diagnostics"], [d.name for d in DIAGNOSTICS], t=g["t"][()])

    def result(self, run_id: str) -> SimulationResult:
        """Rebuild the ``SimulationResult`` of a stored run (no re-simulation)."""
        rec = self.record(run_id)
        if rec.get("status") not in COMPLETE:
            raise StoreError(f"run {run_id} has status {rec.get('status')}: no result to rebuild")
        with self._run_group(run_id) as g:
            _require(g, run_id, [s.name for s in SERIES])
            arrays = {s.name: g[s.name][()] for s in SERIES if s.name in g}
        # shards written before issue 12 have no v_cmd; they had no hardware effects, so v was the command
        arrays.setdefault("v_cmd", arrays["v"])
        return SimulationResult(
            config=RunConfig.model_validate_json(rec["config"]), status=rec["status"], reason=rec.get("reason"),
            t_stop=float(rec["t_stop"]), wall_time=float(rec["sim_wall_time"]), steps=int(rec["steps"]),
            **{s.name: arrays[s.name] for s in SERIES},
        )


def _attr(value: Any) -> Any:
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.generic):
        return value.item()
    return value


def _labelled(group: h5py.Group, names: list[str], t: np.ndarray | None = None) -> pd.DataFrame:
    """The datasets ``names`` of ``group`` (those present) as a frame indexed by t, labelled by their
    ``columns`` attributes."""
    present = [name for name in names if name in group]
    arrays = {name: group[name][()] for name in present}
    columns = {name: tuple(group[name].attrs["columns"]) for name in present}
    return frame(group["t"][()] if t is None else t, arrays, columns)


class SeriesNotStored(StoreError):
    """A read asks for series (or diagnostics) that the run's ``recording`` section chose not to store."""


def _require(group: h5py.Group, run_id: str, names: Sequence[str]) -> None:
    """Raise ``SeriesNotStored`` if ``group`` lacks some of ``names`` because of its run's ``recording`` option.

    A run at the default recording that lacks a series (v_cmd in a shard older than issue 12) is not an error here.
    """
    missing = [name for name in dict.fromkeys(names) if name not in group]
    if not missing:
        return
    recording = json.loads(_attr(group.attrs.get("config", "{}"))).get("recording") or {}
    series, diagnostics = recording.get("series", "all"), recording.get("diagnostics", True)
    if series == "all" and diagnostics:
        return
    option = f"recording.series = {series!r}" if isinstance(series, str) else f"recording.series = {list(series)}"
    option += "" if diagnostics else ", recording.diagnostics = false"
    kept = [name for name in SERIES_NAMES if name in group]
    raise SeriesNotStored(
        f"run {run_id} does not store {'any time series' if missing == ['t'] else ', '.join(missing)}: it was run "
        f"with {option}, so only its metrics" + (f" and {', '.join(kept)}" if kept else "")
        + " were kept. To read them, run it again with a recording section that keeps them (the defaults keep "
          "everything); that is another run id")
