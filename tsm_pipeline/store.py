"""The HDF5 result store: immutable run shards under a small catalogue that is replaced atomically.

Layout of a store at ``store/results.h5``::

    store/results.h5               catalogue (never modified in place; replaced by os.replace)
        /index/runs/<column>       one row per run: run_id, status, timings, config.*, metrics.*
        /index/members/<column>    one row per (study, case, replicate) a run belongs to
        /runs/<run_id>             h5py.ExternalLink into the run's shard
        /meta/shards               every shard this catalogue (or an earlier version) referenced
    store/results.h5.shards/<generation>-<token>.h5   immutable shards, one per commit
        /runs/<run_id>             attrs: config JSON, status, error, traceback, timings, provenance
            t, q, qd, v, e, e_hat, s, A, v_peak, cum    gzip-compressed time series
            metrics/ (attrs)       scalar metrics
            diagnostics/<name>     per-sample diagnostics on the same t grid
    store/results.h5.lock          fcntl.flock lock of the single writer

Crash safety: no file that a published catalogue references is ever opened for writing again. A
commit writes a new shard to ``*.partial``, fsyncs and renames it, then writes the complete new
catalogue to a temporary file, fsyncs it and ``os.replace``s it over the old one (atomic on POSIX),
then fsyncs the directory. A kill at any point leaves either the old catalogue or the new one, and
every shard either catalogue references is complete. See docs/pipeline.md.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import math
import os
import secrets
import signal
import socket
import sys
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pandas as pd

STORE_FORMAT = 1
DEFAULT_STORE = Path("store/results.h5")
ARRAYS = ("t", "q", "qd", "v", "e", "e_hat", "s", "A", "v_peak", "cum")
CUM_COLUMNS = ("cum_v", "cum_v2", "cum_tv")  # running int ||v|| dt, int ||v||^2 dt, total variation
COMPLETE = ("ok", "diverged")
_MAX_ATTR = 60_000  # HDF5 compact attributes hold < 64 KiB


class StoreError(RuntimeError):
    """A store that cannot be opened, read or written; the message says what to do."""


class StoreLocked(StoreError):
    """Another process holds the store's writer lock."""


class StoreWriteError(StoreError):
    """A commit failed (disk full, I/O error); the published catalogue and every earlier run are untouched."""

    def __init__(self, writer: StoreWriter, exc: OSError):
        self.errno = exc.errno
        reason = f"{os.strerror(exc.errno)} (errno {exc.errno})" if exc.errno else str(exc)
        super().__init__(
            f"writing the result store {writer.store.path} failed: {reason}. The store is unchanged: "
            f"the {len(writer.runs)} runs committed before are intact, and the {len(writer._pending)} runs of this "
            "batch were not saved. Free space (or fix the disk) and run the same command again to compute them."
        )


# --- fault injection (tests and issue 5's kill -9 campaign) -------------------------------------

_FAULT_COUNTS: dict[str, int] = {}


def _fault(point: str) -> None:
    """SIGKILL this process at ``point`` if TSM_STORE_FAULT names it ("point" or "point:n")."""
    spec = os.environ.get("TSM_STORE_FAULT")
    if not spec:
        return
    name, _, nth = spec.partition(":")
    if name != point:
        return
    _FAULT_COUNTS[point] = _FAULT_COUNTS.get(point, 0) + 1
    if _FAULT_COUNTS[point] >= int(nth or 1):
        os.kill(os.getpid(), signal.SIGKILL)


def _fsync(path: Path, directory: bool = False) -> None:
    fd = os.open(path, os.O_RDONLY | (os.O_DIRECTORY if directory else 0))
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


# --- typed columnar tables ---------------------------------------------------------------------

_RANK = {"b1": 0, "i8": 1, "f8": 2, "str": 3}


def _kind(value: Any) -> str | None:
    if value is None or value is pd.NA:
        return None
    if isinstance(value, (bool, np.bool_)):
        return "b1"
    if isinstance(value, (int, np.integer)):
        return "i8" if -(2**63) <= int(value) < 2**63 else "f8"
    if isinstance(value, (float, np.floating)):
        return "f8"
    return "str"


class _Column:
    """One typed column. f8: NaN is missing; i8: ``valid`` mask; b1: int8 with -1 missing; str: None."""

    __slots__ = ("kind", "data", "valid")

    def __init__(self, kind: str, data: np.ndarray, valid: np.ndarray | None = None):
        self.kind, self.data, self.valid = kind, data, valid

    @classmethod
    def missing(cls, kind: str, n: int) -> _Column:
        if kind == "f8":
            return cls(kind, np.full(n, np.nan))
        if kind == "i8":
            return cls(kind, np.zeros(n, np.int64), np.zeros(n, bool))
        if kind == "b1":
            return cls(kind, np.full(n, -1, np.int8))
        return cls(kind, np.full(n, None, object))

    @classmethod
    def from_values(cls, kind: str, values: list[Any]) -> _Column:
        n = len(values)
        if kind == "str":
            data = np.empty(n, object)
            data[:] = [None if v is None else (v if isinstance(v, str) else _as_text(v)) for v in values]
            return cls(kind, data)
        if kind == "f8":
            return cls(kind, np.array([math.nan if v is None else float(v) for v in values], np.float64))
        if kind == "i8":
            valid = np.array([v is not None for v in values], bool)
            data = np.array([0 if v is None else int(v) for v in values], np.int64)
            return cls(kind, data, None if valid.all() else valid)
        return cls(kind, np.array([-1 if v is None else int(bool(v)) for v in values], np.int8))

    def promote(self, kind: str) -> _Column:
        """This column converted to the wider ``kind`` (b1 < i8 < f8 < str)."""
        if kind == self.kind:
            return self
        return _Column.from_values(kind, self.values())

    def values(self) -> list[Any]:
        """Python values with None for missing."""
        if self.kind == "f8":
            return [None if math.isnan(v) else v for v in self.data.tolist()]
        if self.kind == "i8":
            vals = self.data.tolist()
            if self.valid is None:
                return vals
            return [v if ok else None for v, ok in zip(vals, self.valid.tolist(), strict=True)]
        if self.kind == "b1":
            return [None if v < 0 else bool(v) for v in self.data.tolist()]
        return list(self.data)

    def take(self, idx: np.ndarray) -> _Column:
        return _Column(self.kind, self.data[idx], None if self.valid is None else self.valid[idx])

    def concat(self, other: _Column) -> _Column:
        kind = max(self.kind, other.kind, key=_RANK.__getitem__)
        a, b = self.promote(kind), other.promote(kind)
        valid = None
        if a.valid is not None or b.valid is not None:
            valid = np.concatenate([
                a.valid if a.valid is not None else np.ones(a.data.size, bool),
                b.valid if b.valid is not None else np.ones(b.data.size, bool),
            ])
        return _Column(kind, np.concatenate([a.data, b.data]), valid)

    def series(self, name: str) -> pd.api.extensions.ExtensionArray | np.ndarray:
        if self.kind == "i8" and self.valid is not None and not self.valid.all():
            return pd.arrays.IntegerArray(self.data, ~self.valid)
        if self.kind == "b1":
            missing = self.data < 0
            return pd.arrays.BooleanArray(self.data == 1, missing) if missing.any() else self.data == 1
        return self.data


def _as_text(value: Any) -> str:
    return value if isinstance(value, str) else json.dumps(value, sort_keys=True, default=str)


class Table:
    """An immutable typed column table (operations return new tables)."""

    def __init__(self, n: int = 0, columns: dict[str, _Column] | None = None):
        self.n = n
        self.columns: dict[str, _Column] = columns or {}

    def __len__(self) -> int:
        return self.n

    def column(self, name: str) -> list[Any]:
        return self.columns[name].values() if name in self.columns else [None] * self.n

    def append(self, rows: list[dict[str, Any]]) -> Table:
        """A new table with ``rows`` added; new keys become columns (missing in older rows)."""
        if not rows:
            return self
        k = len(rows)
        names = list(self.columns)
        seen = set(names)
        for row in rows:
            for name in row:
                if name not in seen:
                    seen.add(name)
                    names.append(name)
        out = {}
        for name in names:
            values = [row.get(name) for row in rows]
            kinds = {kd for kd in map(_kind, values) if kd is not None}
            old = self.columns.get(name)
            if old is None and not kinds:
                kinds = {"f8"}
            kind = max(kinds | ({old.kind} if old else set()), key=_RANK.__getitem__)
            new = _Column.from_values(kind, values)
            head = old if old is not None else _Column.missing(kind, self.n)
            out[name] = head.concat(new)
        return Table(self.n + k, out)

    def take(self, idx: np.ndarray) -> Table:
        return Table(int(idx.size), {name: col.take(idx) for name, col in self.columns.items()})

    def to_h5(self, group: h5py.Group) -> None:
        """Write the columns; a constant column is stored once as a scalar."""
        group.attrs["n_rows"] = self.n
        group.attrs["columns"] = json.dumps([[name, col.kind] for name, col in self.columns.items()])
        for name, col in self.columns.items():
            data = col.data
            if col.kind == "str":
                codes, cats = pd.factorize(pd.Series(data, dtype=object), use_na_sentinel=True)
                if len(cats) == 1 and (codes == 0).all():
                    ds = group.create_dataset(name, data=str(cats[0]), dtype=h5py.string_dtype())
                    ds.attrs["const"] = True
                    continue
                ds = group.create_dataset(name, data=codes.astype(np.int32))
                group.create_dataset(f"{name}::categories", data=np.asarray(cats, dtype=object),
                                     dtype=h5py.string_dtype())
                continue
            if self.n and (col.valid is None or col.valid.all()) and _constant(data):
                ds = group.create_dataset(name, data=data[0])
                ds.attrs["const"] = True
                continue
            group.create_dataset(name, data=data)
            if col.kind == "i8" and col.valid is not None:
                group.create_dataset(f"{name}::valid", data=col.valid)

    @classmethod
    def from_h5(cls, group: h5py.Group | None) -> Table:
        if group is None:
            return cls()
        n = int(group.attrs["n_rows"])
        out = {}
        for name, kind in json.loads(group.attrs["columns"]):
            ds = group[name]
            if ds.attrs.get("const", False):
                value = ds.asstr()[()] if kind == "str" else ds[()]
                data = np.full(n, value, object if kind == "str" else ds.dtype)
                out[name] = _Column(kind, data)
            elif kind == "str":
                codes = ds[()]
                cats = np.asarray(group[f"{name}::categories"].asstr()[()], dtype=object)
                data = np.empty(n, object) if not cats.size else cats[np.maximum(codes, 0)]
                if (codes < 0).any():
                    data[codes < 0] = None
                out[name] = _Column(kind, data)
            else:
                valid = group[f"{name}::valid"][()] if f"{name}::valid" in group else None
                out[name] = _Column(kind, ds[()], valid)
        return cls(n, out)

    def to_frame(self) -> pd.DataFrame:
        if not self.columns:
            return pd.DataFrame(index=pd.RangeIndex(self.n))
        return pd.DataFrame({name: col.series(name) for name, col in self.columns.items()}, copy=False)


def _constant(data: np.ndarray) -> bool:
    if data.dtype.kind == "f":
        return bool(np.all((data == data[0]) | (np.isnan(data) & np.isnan(data[0]))))
    return bool(np.all(data == data[0]))


# --- rows of the run index -------------------------------------------------------------------


def flatten(data: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": [1, 2]}}`` -> ``{"a.b[0]": 1, "a.b[1]": 2}``; None stays a single key."""
    out: dict[str, Any] = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, f"{name}."))
        elif isinstance(value, (list, tuple)):
            for i, item in enumerate(value):
                out[f"{name}[{i}]"] = _as_text(item) if isinstance(item, (list, tuple, dict)) else item
        else:
            out[name] = value
    return out


_META_FIELDS = ("status", "reason", "error", "t_stop", "steps", "sim_wall_time", "run_time", "started", "finished",
                "host", "package_version", "git_commit", "diagnostics_error", "floor_error")


def index_row(record: dict[str, Any], shard: str) -> dict[str, Any]:
    """The run-index row of a worker record: meta columns, flattened config, ``metrics.*``."""
    row: dict[str, Any] = {"run_id": record["run_id"]}
    for name in _META_FIELDS:
        value = record.get(name)
        if name == "error" and isinstance(value, str):
            value = value.strip().splitlines()[-1][:500] if value.strip() else value
        row[name] = value
    row["shard"] = shard
    row.update(flatten(record["config"]))
    for name, value in (record.get("metrics") or {}).items():
        row[f"metrics.{name}"] = value
    return row


# --- the lock --------------------------------------------------------------------------------


class StoreLock:
    """Exclusive fcntl.flock on ``<store>.lock``; released when the holder exits or dies."""

    def __init__(self, path: Path):
        self.path = path
        self.fd: int | None = None

    def holder(self) -> str:
        try:
            return self.path.read_text().strip() or "unknown process"
        except OSError:
            return "unknown process"

    def acquire(self, wait: bool | float = False, on_wait=None) -> None:
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise StoreError(f"cannot create the store lock file {self.path}: {exc.strerror or exc}. "
                             "Is the store folder writable?") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            if exc.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                os.close(fd)
                raise
            store = self.path.name.removesuffix(".lock")
            if wait is False:
                os.close(fd)
                raise StoreLocked(
                    f"the store {store} is being written by another tsm run ({self.holder()}). "
                    "Two runs never write at once: wait for it to finish, or pass --wait to queue behind it."
                ) from None
            if on_wait:
                on_wait(self.holder())
            self._wait(fd, wait)
        os.ftruncate(fd, 0)
        os.write(fd, f"pid {os.getpid()} on {socket.gethostname()} since {time.strftime('%Y-%m-%d %H:%M:%S')}: "
                     f"{' '.join(sys.argv)[:300]}\n".encode())
        self.fd = fd

    def _wait(self, fd: int, wait: bool | float) -> None:
        if wait is True:
            fcntl.flock(fd, fcntl.LOCK_EX)
            return
        deadline = time.monotonic() + float(wait)
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                return
            except OSError:
                if time.monotonic() >= deadline:
                    os.close(fd)
                    raise StoreLocked(f"gave up after {wait} s waiting for the store lock ({self.holder()})") from None
                time.sleep(0.1)

    def release(self) -> None:
        if self.fd is not None:
            with contextlib.suppress(OSError):
                os.ftruncate(self.fd, 0)
            fcntl.flock(self.fd, fcntl.LOCK_UN)
            os.close(self.fd)
            self.fd = None


# --- reading ---------------------------------------------------------------------------------


def _open_catalogue(path: Path) -> h5py.File:
    """The catalogue opened read-only, or a StoreError saying what the path holds instead."""
    if not path.exists():
        if path.is_symlink():
            raise StoreError(f"the result store {path} is a symbolic link to a missing file")
        raise StoreError(f"no result store at {path}; `tsm run SPEC --store {path}` creates it")
    if path.is_dir():
        raise StoreError(f"the result store path {path} is a directory, not a store file; "
                         f"give the file inside it, e.g. --store {path / DEFAULT_STORE.name}")
    if not os.access(path, os.R_OK):
        raise StoreError(f"cannot read the result store {path}: permission denied")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        text = str(exc)
        if exc.errno == errno.EACCES or "Permission denied" in text:
            raise StoreError(f"cannot read the result store {path}: permission denied") from None
        if "signature" in text:
            raise StoreError(f"{path} is not an HDF5 file, so it is not a tsm result store (its first bytes are not "
                             "an HDF5 signature). Choose another --store path; nothing was changed.") from None
        raise StoreError(f"cannot open the result store {path}: {exc}") from None
    try:
        fmt = f.attrs.get("format")
        if fmt is None or "generation" not in f.attrs:
            raise StoreError(
                f"{path} is an HDF5 file but not a tsm result store (it has no tsm catalogue attributes; "
                "another program wrote it?). Choose another --store path; nothing was changed.")
        fmt = int(fmt)
        if fmt > STORE_FORMAT:
            raise StoreError(f"{path} has store format {fmt}, newer than the format {STORE_FORMAT} this "
                             "tsm-pipeline reads: upgrade tsm-pipeline to read or write it. Nothing was changed.")
        if fmt != STORE_FORMAT:
            raise StoreError(f"{path} has store format {fmt}; this tsm-pipeline reads format {STORE_FORMAT} only and "
                             "has no migration from it. Nothing was changed.")
    except BaseException:
        f.close()
        raise
    return f



class ResultStore:
    """Read access to a result store (and ``writer()`` for the single writer).

    Every read opens the current catalogue once, so a call sees one consistent version even while
    a writer publishes a new one; readers never take the lock.

    Examples
    --------
    >>> store = ResultStore("store/results.h5")
    >>> idx = store.index()
    >>> ok = idx[(idx.study == "exp1") & (idx.status == "ok")]
    >>> ts = store.timeseries(ok.run_id.iloc[0])     # DataFrame indexed by t
    """

    def __init__(self, path: str | os.PathLike = DEFAULT_STORE):
        self.path = Path(path)

    def __repr__(self) -> str:
        return f"ResultStore({str(self.path)!r})"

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
            out["metrics"] = {k: _attr(v) for k, v in g["metrics"].attrs.items()} if "metrics" in g else {}
            out["arrays"] = sorted(k for k in g.keys() if isinstance(g[k], h5py.Dataset))
            out["diagnostics"] = sorted(g["diagnostics"].keys()) if "diagnostics" in g else []
        return out

    def config(self, run_id: str):
        """The resolved RunConfig of a stored run."""
        from .schemas import RunConfig

        return RunConfig.model_validate_json(self.record(run_id)["config"])

    def metrics(self, run_id: str) -> dict[str, Any]:
        return self.record(run_id)["metrics"]

    def arrays(self, run_id: str) -> dict[str, np.ndarray]:
        """The stored time series of a run as numpy arrays (shapes of ``SimulationResult``)."""
        with self._run_group(run_id) as g:
            return {k: g[k][()] for k in g.keys() if isinstance(g[k], h5py.Dataset)}

    def timeseries(self, run_id: str) -> pd.DataFrame:
        """The time series indexed by t: q1..q3, qd1.., v1.., e1.., e_hat1.., s1.., A, v_peak, cum_v, cum_v2, cum_tv."""
        arrays = self.arrays(run_id)
        if "t" not in arrays:
            raise StoreError(f"run {run_id} has no time series (status {self.record(run_id).get('status')})")
        return _frame(arrays, {"cum": CUM_COLUMNS})

    def diagnostics(self, run_id: str) -> pd.DataFrame:
        """Per-sample diagnostics of a run, indexed by t."""
        with self._run_group(run_id) as g:
            if "diagnostics" not in g or "t" not in g:
                raise StoreError(f"run {run_id} has no diagnostics")
            arrays = {"t": g["t"][()], **{k: v[()] for k, v in g["diagnostics"].items()}}
        return _frame(arrays, {})

    def result(self, run_id: str):
        """Rebuild the ``SimulationResult`` of a stored run (no re-simulation)."""
        from .result import SimulationResult
        from .schemas import RunConfig

        rec = self.record(run_id)
        if rec.get("status") not in COMPLETE:
            raise StoreError(f"run {run_id} has status {rec.get('status')}: no result to rebuild")
        arrays = self.arrays(run_id)
        return SimulationResult(
            config=RunConfig.model_validate_json(rec["config"]), status=rec["status"], reason=rec.get("reason"),
            t_stop=float(rec["t_stop"]), wall_time=float(rec["sim_wall_time"]), steps=int(rec["steps"]),
            **{k: arrays[k] for k in ARRAYS},
        )

    def writer(self, wait: bool | float = False, **kwargs) -> StoreWriter:
        """The single writer of this store (a context manager holding the lock)."""
        return StoreWriter(self, wait=wait, **kwargs)


def _attr(value: Any) -> Any:
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.generic):
        return value.item()
    return value


def _frame(arrays: dict[str, np.ndarray], names: dict[str, tuple[str, ...]]) -> pd.DataFrame:
    """A DataFrame indexed by t: 1-D arrays as columns, (N, k) arrays as name1..namek (or ``names``)."""
    cols: dict[str, np.ndarray] = {}
    keys = [k for k in ARRAYS if k in arrays] + sorted(k for k in arrays if k not in ARRAYS)
    for key in keys:
        arr = arrays[key]
        if key == "t":
            continue
        if arr.ndim == 1:
            cols[key] = arr
        else:
            labels = names.get(key) or tuple(f"{key}{i + 1}" for i in range(arr.shape[1]))
            cols.update({label: arr[:, i] for i, label in enumerate(labels)})
    return pd.DataFrame(cols, index=pd.Index(arrays["t"], name="t"))


# --- writing ---------------------------------------------------------------------------------


class StoreWriter:
    """The one writer of a store: buffers completed runs and commits them as shard + new catalogue.

    Use as a context manager; it holds the store lock from ``__enter__`` to ``__exit__`` and commits
    whatever is buffered on exit (also on an exception: buffered runs are complete).
    """

    def __init__(self, store: ResultStore, wait: bool | float = False, on_wait=None, max_runs: int = 32,
                 max_bytes: int = 256 << 20, max_age: float = 5.0):
        self.store = store
        self.wait, self.on_wait = wait, on_wait
        self.max_runs, self.max_bytes, self.max_age = max_runs, max_bytes, max_age
        self.lock = StoreLock(store.lock_path)
        self.runs, self.members = Table(), Table()
        self.generation = 0
        self.shards: list[str] = []
        self.links: dict[str, str] = {}
        self._status: dict[str, str] = {}
        self._pending: list[dict[str, Any]] = []
        self._member_changes: dict[str, list[tuple[str, str, str, int]]] = {}
        self._pending_bytes = 0
        self._last_commit = time.monotonic()
        self.commits = 0

    # context ------------------------------------------------------------------------------
    def __enter__(self) -> StoreWriter:
        self.store.check()  # a path holding something else is an error before any lock file is made
        self.lock.acquire(self.wait, self.on_wait)
        try:
            self._load()
            self._collect_garbage()
        except BaseException:
            self.lock.release()
            raise
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            if exc_type is None or not issubclass(exc_type, StoreWriteError):
                self.commit()
        except Exception:
            if exc_type is None:
                raise
            # already failing (e.g. the disk is full): keep the first error; the buffered runs are
            # lost, the published catalogue is untouched
        finally:
            self.lock.release()

    def _load(self) -> None:
        path = self.store.path
        if not path.exists():
            return
        with self.store._catalogue() as f:
            self.generation = int(f.attrs.get("generation", 0))
            self.runs = Table.from_h5(f.get("index/runs"))
            self.members = Table.from_h5(f.get("index/members"))
            self.shards = list(f["meta/shards"].asstr()[()]) if "meta/shards" in f else []
        self.links = dict(zip(self.runs.column("run_id"), self.runs.column("shard"), strict=True))
        self._status = dict(zip(self.runs.column("run_id"), self.runs.column("status"), strict=True))

    def _collect_garbage(self) -> None:
        """Remove what writers that died left behind (we hold the lock, so no writer is running).

        That is: partial files, and complete shards newer than the catalogue that it does not
        reference (a writer killed between its shard rename and its catalogue replace). Without a
        catalogue nothing is deleted, so shards stay recoverable.
        """
        folder = self.store.path.parent
        for tmp in folder.glob(f".{self.store.path.name}.*.tmp.h5"):
            tmp.unlink(missing_ok=True)
        if not self.store.shard_dir.exists():
            return
        known = set(self.shards)
        for item in self.store.shard_dir.iterdir():
            if item.name.endswith(".partial"):
                item.unlink(missing_ok=True)
            elif (self.store.path.exists() and item.suffix == ".h5" and item.name[:6].isdigit()
                  and int(item.name[:6]) > self.generation and f"{self.store.shard_dir.name}/{item.name}" not in known):
                item.unlink(missing_ok=True)

    # state --------------------------------------------------------------------------------
    def status(self, run_id: str) -> str | None:
        """Status of a run in the store (committed or buffered), None if absent."""
        for rec in reversed(self._pending):
            if rec["run_id"] == run_id:
                return rec["status"]
        return self._status.get(run_id)

    def members_of(self, study: str) -> list[tuple[str, str, int]]:
        """The (run_id, case, replicate) rows of ``study`` (including a pending change)."""
        if study in self._member_changes:
            return [(rid, case, rep) for rid, _, case, rep in self._member_changes[study]]
        rows = zip(*(self.members.column(c) for c in ("run_id", "study", "case", "replicate")), strict=True)
        return [(rid, case, rep) for rid, st, case, rep in rows if st == study]

    def set_study_members(self, study: str, rows: Iterable[tuple[str, str, int]]) -> None:
        """Make ``rows`` = (run_id, case, replicate) the members of ``study``, in this order.

        They replace the study's previous members at the next commit (a no-op if unchanged). Only
        members whose run is stored appear in ``ResultStore.index()``.
        """
        rows = [(str(rid), str(case), int(rep)) for rid, case, rep in rows]
        if rows == self.members_of(study):
            return
        self._member_changes[study] = [(rid, study, case, rep) for rid, case, rep in rows]

    def add(self, record: dict[str, Any]) -> None:
        """Buffer a finished run (a worker record); commit when the batch is full."""
        self._pending.append(record)
        arrays = [*(record.get("arrays") or {}).values(), *(record.get("diagnostics") or {}).values()]
        self._pending_bytes += sum(np.asarray(a).nbytes for a in arrays)
        self.maybe_commit()

    def maybe_commit(self) -> bool:
        """Commit if the buffer holds max_runs runs or max_bytes, or is older than max_age seconds."""
        if not self._pending and not self._member_changes:
            return False
        if (len(self._pending) >= self.max_runs or self._pending_bytes >= self.max_bytes
                or time.monotonic() - self._last_commit >= self.max_age):
            self.commit()
            return True
        return False

    @property
    def pending(self) -> int:
        return len(self._pending)

    # commit -------------------------------------------------------------------------------
    def commit(self) -> None:
        """Publish the buffered runs: write shard, fsync, rename; write catalogue, fsync, os.replace."""
        if not self._pending and not self._member_changes:
            self._last_commit = time.monotonic()
            return
        if self.lock.fd is None:
            raise StoreError("commit() outside the writer context (the lock is not held)")
        _fault("commit")
        try:
            self._publish()
        except OSError as exc:
            raise StoreWriteError(self, exc) from exc

    def _publish(self) -> None:
        generation = self.generation + 1
        token = secrets.token_hex(4)
        records = {rec["run_id"]: rec for rec in self._pending}  # the latest record of a run wins
        shards, links = list(self.shards), dict(self.links)
        if records:
            shard_rel = f"{self.store.shard_dir.name}/{generation:06d}-{token}.h5"
            self._write_shard(self.store.path.parent / shard_rel, list(records.values()))
            shards.append(shard_rel)
            links.update(dict.fromkeys(records, shard_rel))
        runs = self.runs
        if records:
            ids = runs.column("run_id")
            keep = np.array([rid not in records for rid in ids], bool)
            runs = runs.take(np.flatnonzero(keep)).append(
                [index_row(rec, links[rid]) for rid, rec in records.items()])
        members = self.members
        if self._member_changes:
            studies = members.column("study")
            keep = np.array([st not in self._member_changes for st in studies], bool)
            members = members.take(np.flatnonzero(keep)).append([
                dict(zip(("run_id", "study", "case", "replicate"), row, strict=True))
                for rows in self._member_changes.values() for row in rows])
        try:
            self._write_catalogue(runs, members, links, shards, generation, token)
        except BaseException:
            if records and not self._published(generation):  # reclaim the unreferenced shard's space now
                (self.store.path.parent / shard_rel).unlink(missing_ok=True)
            raise
        self.runs, self.members, self.links, self.shards, self.generation = runs, members, links, shards, generation
        self._status.update({rid: rec["status"] for rid, rec in records.items()})
        self._pending, self._member_changes, self._pending_bytes = [], {}, 0
        self._last_commit = time.monotonic()
        self.commits += 1
        # published by os.replace above; the state is updated first, so a failing fsync of the folder
        # cannot make this writer forget (or delete) runs that a reader may already see
        _fsync(self.store.path.parent, directory=True)
        _fault("catalogue-replaced")

    def _published(self, generation: int) -> bool:
        """True unless the catalogue on disk is known to be older than ``generation``."""
        try:
            with h5py.File(self.store.path, "r") as f:
                return int(f.attrs.get("generation", 0)) >= generation
        except Exception:  # unknown: keep the shard (the next writer's cleanup decides)
            return self.store.path.exists()

    def _write_shard(self, final: Path, records: list[dict[str, Any]]) -> None:
        final.parent.mkdir(parents=True, exist_ok=True)
        ignore = final.parent / ".gitignore"
        if not ignore.exists():
            ignore.write_text("# tsm result shards: data, not source\n*\n")

        def fill(f: h5py.File) -> None:
            runs = f.create_group("runs")
            for rec in records:
                _write_run(runs.create_group(rec["run_id"]), rec)

        _publish(final.with_name(final.name + ".partial"), final, fill, "shard")
        _fsync(final.parent, directory=True)
        _fault("shard-renamed")

    def _write_catalogue(self, runs: Table, members: Table, links: dict[str, str], shards: list[str],
                         generation: int, token: str) -> None:
        path = self.store.path
        path.parent.mkdir(parents=True, exist_ok=True)

        def fill(f: h5py.File) -> None:
            f.attrs["generation"] = generation
            f.attrs["updated"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
            f.attrs["writer"] = f"{socket.gethostname()} pid {os.getpid()}"
            runs.to_h5(f.create_group("index/runs"))
            members.to_h5(f.create_group("index/members"))
            f.create_dataset("meta/shards", data=np.asarray(shards, dtype=object), dtype=h5py.string_dtype())
            group = f.create_group("runs")
            for rid, shard in links.items():
                group[rid] = h5py.ExternalLink(shard, f"/runs/{rid}")

        _publish(path.with_name(f".{path.name}.{token}.tmp.h5"), path, fill, "catalogue")


def _publish(tmp: Path, final: Path, fill: Callable[[h5py.File], None], fault: str) -> None:
    """Build an HDF5 file in memory with ``fill``, write it to ``tmp``, fsync it and rename it to ``final``.

    ``final`` appears complete or not at all (rename is atomic); on any failure ``tmp`` is removed (the
    writer holds the lock, so nobody else can be writing it). Fault points for the kill tests: ``fault``
    half-way through the bytes and ``<fault>-written`` before the rename.
    """
    try:
        with _memory_file() as f:
            f.attrs["format"] = STORE_FORMAT
            fill(f)
            image = _image(f)
        _write_bytes(tmp, image, fault)
        _fsync(tmp)
        _fault(f"{fault}-written")
        os.replace(tmp, final)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _memory_file() -> h5py.File:
    """An HDF5 file in memory only (core driver, no backing store).

    Files are built in memory and then written with plain ``os.write``: a full disk is then an
    ordinary OSError, whereas HDF5 that fails to write its own file can crash the process on close.
    """
    return h5py.File(f"tsm-{os.getpid()}-{secrets.token_hex(6)}.h5", "w", driver="core", backing_store=False)


def _image(f: h5py.File) -> bytes:
    f.flush()
    return f.id.get_file_image()


def _write_bytes(path: Path, data: bytes, fault: str) -> None:
    """Write ``data`` to a new file ``path`` (``fault`` fires half-way, for the kill tests)."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    try:
        view, half, done, fired = memoryview(data), len(data) // 2, 0, False
        while done < len(view):
            done += os.write(fd, view[done:half] if done < half else view[done:])
            if done >= half and not fired:
                fired = True
                _fault(fault)
    finally:
        os.close(fd)


def _write_run(group: h5py.Group, rec: dict[str, Any]) -> None:
    """One run group of a shard: provenance attributes, compressed arrays, metrics, diagnostics."""
    attrs = group.attrs
    attrs["run_id"] = rec["run_id"]
    attrs["config"] = json.dumps(rec["config"], sort_keys=True)
    for key in ("canonical", "status", "reason", "error", "traceback", "started", "finished", "host",
                "package_version", "git_commit", "diagnostics_error", "floor_error", "python"):
        value = rec.get(key)
        if value is not None:
            text = str(value)
            attrs[key] = text if len(text) <= _MAX_ATTR else text[: _MAX_ATTR // 2] + "\n...\n" + text[-_MAX_ATTR // 2:]
    for key in ("t_stop", "sim_wall_time", "run_time"):
        if rec.get(key) is not None:
            attrs[key] = float(rec[key])
    for key in ("steps", "pid"):
        if rec.get(key) is not None:
            attrs[key] = int(rec[key])
    for name, arr in (rec.get("arrays") or {}).items():
        _dataset(group, name, arr)
    metrics = group.create_group("metrics")
    for name, value in (rec.get("metrics") or {}).items():
        metrics.attrs[name] = value if isinstance(value, str) else float(value)
    if rec.get("diagnostics"):
        diag = group.create_group("diagnostics")
        for name, arr in rec["diagnostics"].items():
            _dataset(diag, name, arr)


def _dataset(group: h5py.Group, name: str, arr: Any) -> None:
    arr = np.asarray(arr)
    if arr.size >= 512 and arr.dtype.kind in "fiub":
        group.create_dataset(name, data=arr, compression="gzip", compression_opts=4, shuffle=True)
    else:
        group.create_dataset(name, data=arr)
