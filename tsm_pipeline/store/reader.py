"""The HDF5 result store: immutable run shards under a catalogue made of a base file and an append-only log.

Layout of a store at ``store/results.h5`` (store format 3)::

    store/results.h5               catalogue base (never modified in place; replaced by os.replace)
        /index/runs/<column>       one row per run: run_id, status, timings, shard, config.*, metrics.*
        /index/members/<column>    one row per (study, case, replicate) a run belongs to
        /meta/shards               every shard this catalogue (or an earlier version) referenced
        /meta/studies              JSON: study name -> its specification (grid, zip, cases, report: block)
        attrs: format, generation  (the commit this base is the state after)
    store/results.h5.log/<generation>.json   one immutable file per commit since the base: the index rows
                                   of its runs, the runs it removed, the studies whose members or spec it set,
                                   the shard it wrote (catalogue.Snapshot.apply reads it)
    store/results.h5.shards/<generation>-<token>.h5   immutable shards, one per commit that added runs
        /contract                  JSON, once per shard: description and units of every series,
                                   diagnostic and metric of the recorded-data contract
        /runs/<run_id>/record      JSON: config (as JSON text), status, reason, error, traceback, timings,
                                   provenance, ``metrics`` (name -> value) and ``layout``
        /runs/<run_id>/series      (components, samples) block of the time series t, q, qd, v, e, e_hat, s,
                                   A, v_peak, cum, v_cmd (config.series.SERIES) that the run recorded
        /runs/<run_id>/diagnostics the same for the diagnostics (sim.contract.DIAGNOSTICS), on the t grid
    store/results.h5.lock          fcntl.flock lock of the single writer

A block is gzip-compressed (level 1, shuffle) and holds the arrays of one dtype (float64, or float32
if the run was recorded so); arrays of another dtype or length go to ``series1``, ``series2``, ...
``layout[part][name]`` gives a recorded array's block, first row, ndim, column labels (as in
``SimulationResult.to_frame()``) and units; a series the run did not record is absent.

Crash safety: no file that a published catalogue references is ever opened for writing again. A
commit writes a new shard to ``*.partial``, fsyncs and renames it, then publishes its log file the
same way (temporary file, fsync, rename, fsync of the folder). Every ``max_log`` commits the writer
compacts: it writes the whole catalogue to a temporary file, fsyncs it, ``os.replace``s the base, and
only then deletes the log files the new base includes. A reader takes the base and the log files that
follow its generation without a gap (and starts over if a compaction removed one meanwhile), so it
sees the state after some commit; a kill at any point leaves a catalogue whose every run resolves.
See docs/pipeline.md.
"""

from __future__ import annotations

import contextlib
import difflib
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pandas as pd

from ..config.schemas import SERIES_NAMES, RunConfig, upgrade_config
from ..config.series import SERIES
from ..sim.contract import DIAGNOSTICS, frame
from ..sim.result import SimulationResult
from .base import COMPLETE, DEFAULT_STORE, StoreError, _open_catalogue
from .catalogue import Snapshot, read_snapshot, state_key
from .table import Table


class StoreReader:
    """Read access to a result store (``ResultStore`` adds ``writer()`` for the single writer).

    Every read takes one snapshot of the catalogue (base plus log), so a call sees one consistent
    version even while a writer publishes a new one; readers never take the lock.

"""

    def __init__(self, path: str | os.PathLike = DEFAULT_STORE):
        if isinstance(path, str) and not path.strip():  # Path('') would be the current folder
            raise StoreError(f"an empty result store path: give the store file, e.g. {DEFAULT_STORE}")
        self.path = Path(path)
        self._located: tuple[tuple, dict[str, str]] | None = None  # (catalogue state, run id -> shard)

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

    def _snapshot(self) -> Snapshot:
        return read_snapshot(self.path)

    def _tables(self) -> tuple[Table, Table]:
        snap = self._snapshot()
        return snap.runs_table(), snap.members_table()

    def _locations(self) -> dict[str, str]:
        """run id -> shard of the current snapshot; kept while the catalogue is unchanged, so reading many
        runs one by one does not read the whole index each time."""
        try:
            key = state_key(self.path)
        except FileNotFoundError:
            with self._catalogue():  # raises the StoreError for a missing store
                pass
            raise
        if self._located is None or self._located[0] != key:
            locations = self._snapshot().locations()
            with contextlib.suppress(FileNotFoundError):
                if state_key(self.path) == key:  # nothing was published while it was read
                    self._located = key, locations
            return locations
        return self._located[1]

    def runs(self) -> pd.DataFrame:
        """One row per stored run: run_id, status, timings, config columns, ``metrics.*``."""
        runs, _ = self._tables()
        if not runs.columns:  # a catalogue that holds study members but no run yet
            return pd.DataFrame({"run_id": pd.Series([], dtype=object)})
        return upgrade_columns(runs.to_frame())

    def index(self, study: str | None = None, status: str | None = None) -> pd.DataFrame:
        """One row per run and study membership: run_id, study, case, replicate, then ``runs()``.

        A run shared by two studies (the same resolved configuration) is stored once and listed
        once per study. Columns are typed: float64, int64, bool, object for strings (nullable
        Int64/boolean where a column is missing for some runs, e.g. branch-specific fields).
        """
        runs, members = self._tables()
        rf, mf = upgrade_columns(runs.to_frame()), members.to_frame()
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
        return {name: json.loads(text) for name, text in self._snapshot().specs.items()}

    def run_ids(self) -> list[str]:
        return sorted(self._locations())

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
        """The run's group in its shard and its record (the JSON ``record`` dataset, parsed)."""
        rel = self._locations().get(run_id)
        if rel is None:
            raise StoreError(f"run {run_id!r} is not in {self.path}")
        try:
            g = h5py.File(self.path.parent / rel, "r")
        except OSError as exc:
            raise StoreError(f"the shard {rel} that holds run {run_id} cannot be opened ({exc}); "
                             "the store was changed outside tsm") from None
        with g:
            group = g[f"runs/{run_id}"]
            yield group, json.loads(group["record"].asstr()[()])

    def record(self, run_id: str) -> dict[str, Any]:
        """Attributes of a stored run (config JSON, status, error, traceback, timings, provenance), its
        ``metrics`` and the names of its recorded ``arrays`` and ``diagnostics``."""
        with self._run_group(run_id) as (_, rec):
            layout = rec.pop("layout")
        rec["arrays"] = sorted(layout["series"])
        rec["diagnostics"] = sorted(layout["diagnostics"])
        return rec

    def config(self, run_id: str):
        """The resolved RunConfig of a stored run."""
        return RunConfig.model_validate(upgrade_config(json.loads(self.record(run_id)["config"])))

    def metrics(self, run_id: str) -> dict[str, Any]:
        return self.record(run_id)["metrics"]

    def arrays(self, run_id: str) -> dict[str, np.ndarray]:
        """The stored time series of a run as numpy arrays (shapes of ``SimulationResult``; the dtype it was
        recorded with; only the series the run recorded)."""
        with self._run_group(run_id) as (g, rec):
            return _read(g, rec["layout"]["series"], [s.name for s in SERIES])

    def timeseries(self, run_id: str | Sequence[str], series: Sequence[str] | None = None) -> pd.DataFrame:
        """The time series of a run, or of several runs in long (tidy) form.

        One run id: a frame indexed by t, with the columns of ``SimulationResult.to_frame()``: q1..q3,
        qd1.., v1.., e1..e3, e_hat1.., s1.., A, v_peak, cum_v, cum_v2, cum_tv (labels read from the shard;
        only the series the run recorded).
        A list of ids: one frame with a row per (run, sample), columns run_id, t, then those columns
        (a run without some series, e.g. a two-column e_hat, has NaN there), ready for ``groupby("run_id")``.
        ``series`` reads only those series of ``config.series.SERIES`` (e.g. ``("e", "v")``: e1..e3, v1..v3; one
        name alone may be a string); an unknown name is a ValueError that lists the series.
        """
        series = series_names(series)
        if not isinstance(run_id, str):
            parts = [self.timeseries(rid, series).reset_index().assign(run_id=rid) for rid in run_id]
            if not parts:
                return pd.DataFrame(columns=["run_id", "t"])
            long = pd.concat(parts, ignore_index=True)
            return long[["run_id", "t", *(c for c in long.columns if c not in ("run_id", "t"))]]
        with self._run_group(run_id) as (g, rec):
            _require(rec, run_id, ("t", *(series or ())))
            layout = rec["layout"]["series"]
            if "t" not in layout:
                raise StoreError(f"run {run_id} has no time series (status {rec.get('status')})")
            names = ["t", *(s.name for s in SERIES[1:] if series is None or s.name in series)]
            return _labelled(_read(g, layout, names), layout)

    def diagnostics(self, run_id: str) -> pd.DataFrame:
        """Per-sample diagnostics of a run indexed by t, columns as in ``sim.contract.DIAGNOSTICS``."""
        with self._run_group(run_id) as (g, rec):
            _require(rec, run_id, ("t", "diagnostics"))
            layout = rec["layout"]
            if not layout["diagnostics"] or "t" not in layout["series"]:
                raise StoreError(f"run {run_id} has no diagnostics")
            arrays = _read(g, layout["diagnostics"], [d.name for d in DIAGNOSTICS])
            arrays["t"] = _read(g, layout["series"], ["t"])["t"]
            return _labelled(arrays, layout["diagnostics"])

    def result(self, run_id: str) -> SimulationResult:
        """Rebuild the ``SimulationResult`` of a stored run (no re-simulation)."""
        rec = self.record(run_id)
        if rec.get("status") not in COMPLETE:
            raise StoreError(f"run {run_id} has status {rec.get('status')}: no result to rebuild")
        with self._run_group(run_id) as (g, rec):
            _require(rec, run_id, [s.name for s in SERIES])
            arrays = _read(g, rec["layout"]["series"], [s.name for s in SERIES])
        missing = [s.name for s in SERIES if s.name not in arrays]
        if missing:
            raise StoreError(f"run {run_id} was recorded without the series {missing}: no result to rebuild")
        return SimulationResult(
            config=RunConfig.model_validate(upgrade_config(json.loads(rec["config"]))), status=rec["status"],
            reason=rec.get("reason"),
            t_stop=float(rec["t_stop"]), wall_time=float(rec["sim_wall_time"]), steps=int(rec["steps"]),
            series={s.name: arrays[s.name] for s in SERIES},
        )


# Index columns renamed since they were written: the configured metric windows (issue 9's section ``metrics``) are
# ``evaluation.*`` since issue 20, apart from the results ``metrics.*``.
_RENAMED_COLUMNS = ("torque_window", "error_window", "settling_threshold")


def upgrade_columns(frame: pd.DataFrame) -> pd.DataFrame:
    """The index columns of runs stored by an earlier version under today's names (a store can hold both)."""
    old = {c: "evaluation." + c[8:] for c in frame.columns
           if c.startswith("metrics.") and c[8:].split("[")[0] in _RENAMED_COLUMNS}
    both = {c: new for c, new in old.items() if new in frame}  # rows of both versions: one column
    filled = {new: frame[new].where(frame[new].notna(), frame[c]) for c, new in both.items()}
    out = frame.drop(columns=list(both)).rename(columns=old)
    return out.assign(**filled) if filled else out


def series_names(series: Sequence[str] | str | None) -> tuple[str, ...] | None:
    """``series`` as a tuple of names of ``config.series.SERIES`` (None stays None); ValueError naming each unknown
    name with the closest series, or the series a column label belongs to."""
    if series is None:
        return None
    names = (series,) if isinstance(series, str) else tuple(series)
    known = [s.name for s in SERIES]
    unknown = [name for name in names if name not in known]
    if not unknown:
        return names
    owner = {column: s.name for s in SERIES for column in s.columns if column != s.name}
    hints = []
    for name in unknown:
        close = difflib.get_close_matches(str(name), known, n=1)
        if name in owner:
            hints.append(f"{name!r} is a column of the series {owner[name]!r}")
        elif close:
            hints.append(f"did you mean {close[0]!r} for {name!r}?")
    raise ValueError(f"timeseries: unknown series {', '.join(map(repr, unknown))}"
                     + (f" ({'; '.join(hints)})" if hints else "")
                     + f"; the series are {', '.join(known)} (config.series.SERIES)")


def _read(group: h5py.Group, layout: dict[str, dict[str, Any]], names: list[str]) -> dict[str, np.ndarray]:
    """The arrays ``names`` (those recorded) cut out of their blocks, each block read once."""
    present = [name for name in names if name in layout]
    blocks = {ds: group[ds][()] for ds in {layout[name]["dataset"] for name in present}}
    out = {}
    for name in present:
        item = layout[name]
        rows = blocks[item["dataset"]][item["row"]: item["row"] + len(item["columns"])]
        out[name] = rows[0].copy() if item["ndim"] == 1 else np.ascontiguousarray(rows.T)
    return out


def _labelled(arrays: dict[str, np.ndarray], layout: dict[str, dict[str, Any]]) -> pd.DataFrame:
    """``arrays`` (with t) as a frame indexed by t, labelled by the layout's columns."""
    t = arrays.pop("t")
    return frame(t, arrays, {name: tuple(layout[name]["columns"]) for name in arrays})


class SeriesNotStored(StoreError):
    """A read asks for series (or diagnostics) that the run's ``recording`` section chose not to store."""


def _require(rec: dict[str, Any], run_id: str, names: Sequence[str]) -> None:
    """Raise ``SeriesNotStored`` if the run (its shard ``record``) lacks some of ``names`` ("diagnostics" for the
    diagnostics) because of its ``recording`` option; a run at the default recording is not an error here."""
    layout = rec["layout"]
    present = set(layout["series"]) | ({"diagnostics"} if layout["diagnostics"] else set())
    missing = [name for name in dict.fromkeys(names) if name not in present]
    if not missing:
        return
    recording = json.loads(rec.get("config") or "{}").get("recording") or {}
    series, diagnostics = recording.get("series", "all"), recording.get("diagnostics", True)
    if series == "all" and diagnostics:
        return
    option = f"recording.series = {series!r}" if isinstance(series, str) else f"recording.series = {list(series)}"
    option += "" if diagnostics else ", recording.diagnostics = false"
    kept = [name for name in SERIES_NAMES if name in layout["series"]]
    raise SeriesNotStored(
        f"run {run_id} does not store {'any time series' if missing == ['t'] else ', '.join(missing)}: it was run "
        f"with {option}, so only its metrics" + (f" and {', '.join(kept)}" if kept else "")
        + " were kept. To read them, run it again with a recording section that keeps them (the defaults keep "
          "everything); that is another run id")
