"""The one writer of a store: buffers completed runs and commits each batch as a shard plus a catalogue log entry."""

from __future__ import annotations

import json
import os
import secrets
import time
import zlib
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from ..config.series import SERIES
from ..sim.contract import BOUNDS_METRICS, DIAGNOSTICS, FLOOR_METRICS, LIMIT_METRICS, by_name, width
from ..sim.metrics import METRICS
from .base import StoreError, StoreWriteError, _fault, _fsync
from .catalogue import Snapshot, append_entry, compact, encode, entry_path, log_dir, prune_log, read_snapshot
from .lock import StoreLock
from .publish import _publish
from .reader import StoreReader
from .table import index_row


class StoreWriter:
    """The one writer of a store: buffers completed runs and commits them as shard + catalogue log entry.

    Use as a context manager; it holds the store lock from ``__enter__`` to ``__exit__`` and commits
    whatever is buffered on exit (also on an exception: buffered runs are complete). A commit appends
    one log entry; when the log would hold more than ``max_log`` entries or ``max_log_bytes`` bytes the
    commit instead compacts the catalogue into a new base file (``max_log=0``: every commit rewrites the
    catalogue, as store format 2 did). ``max_log`` defaults to 64, or to ``TSM_STORE_MAX_LOG`` if set (the
    kill -9 tests use it to make a `tsm run` compact often).
    """

    def __init__(self, store: StoreReader, wait: bool | float = False, on_wait=None, max_runs: int = 32,
                 max_bytes: int = 256 << 20, max_age: float = 5.0, max_log: int | None = None,
                 max_log_bytes: int = 32 << 20):
        self.store = store
        self.wait, self.on_wait = wait, on_wait
        self.max_runs, self.max_bytes, self.max_age = max_runs, max_bytes, max_age
        self.max_log = int(os.environ.get("TSM_STORE_MAX_LOG", 64)) if max_log is None else max_log
        self.max_log_bytes = max_log_bytes
        self.lock = StoreLock(store.lock_path)
        self.snapshot = Snapshot()
        self._status: dict[str, str] = {}
        self._pending: list[dict[str, Any]] = []
        self._member_changes: dict[str, list[tuple[str, str, int]]] = {}
        self._spec_changes: dict[str, str] = {}  # study -> its spec as JSON (pipeline.study.Study), for the report
        self._pending_bytes = 0
        self._removed: set[str] = set()  # run ids to drop from the catalogue at the next commit
        self._prune = False  # list only the referenced shards in the next catalogue (``drop_unreferenced_shards``)
        self._last_commit = time.monotonic()
        self.commits = 0
        self.compactions = 0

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
        if not self.store.path.exists():
            return
        self.snapshot = read_snapshot(self.store.path)
        runs = self.snapshot.runs_table()
        self._status = dict(zip(runs.column("run_id"), runs.column("status"), strict=True))

    @property
    def generation(self) -> int:
        return self.snapshot.generation

    @property
    def committed(self) -> int:
        """Runs in the published catalogue."""
        return len(self._status)

    def _collect_garbage(self) -> None:
        """Remove what writers that died left behind (we hold the lock, so no writer is running).

        That is: partial files, log files a killed compaction had already folded into the base, and
        complete shards newer than the catalogue that it does not reference (a writer killed between
        its shard rename and its log entry or catalogue replace). Without a catalogue no shard is
        deleted, so shards stay recoverable (log files without their base are of no use and go).
        """
        folder = self.store.path.parent
        for tmp in folder.glob(f".{self.store.path.name}.*.tmp.h5"):
            tmp.unlink(missing_ok=True)
        exists = self.store.path.exists()
        prune_log(self.store.path, self.snapshot.base_generation if exists else 1 << 62)
        if not self.store.shard_dir.exists():
            return
        known = set(self.snapshot.shards)
        for item in self.store.shard_dir.iterdir():
            if item.name.endswith(".partial"):
                item.unlink(missing_ok=True)
            elif (exists and item.suffix == ".h5" and item.name[:6].isdigit()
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
            return list(self._member_changes[study])
        return self.snapshot.members_of(study)

    def set_study_members(self, study: str, rows: Iterable[tuple[str, str, int]]) -> None:
        """Make ``rows`` = (run_id, case, replicate) the members of ``study``, in this order.

        They replace the study's previous members at the next commit (a no-op if unchanged). Only
        members whose run is stored appear in ``ResultStore.index()``.
        """
        rows = [(str(rid), str(case), int(rep)) for rid, case, rep in rows]
        if rows == self.members_of(study):
            return
        self._member_changes[study] = rows

    def set_study_spec(self, study: str, spec: dict[str, Any]) -> None:
        """Store the study's specification (``Study.model_dump(mode="json")``) at the next commit (a no-op if
        unchanged); the report reads its description and its ``report:`` block."""
        text = json.dumps(spec, sort_keys=True)
        if self._spec_changes.get(study, self.snapshot.specs.get(study)) != text:
            self._spec_changes[study] = text

    def remove_runs(self, run_ids: Iterable[str]) -> None:
        """Drop these runs (index rows, study memberships) at the next commit; their shards stay
        on disk until ``drop_unreferenced_shards``."""
        ids = {str(rid) for rid in run_ids}
        self._removed |= ids
        self._pending = [rec for rec in self._pending if rec["run_id"] not in ids]
        for rid in ids:
            self._status.pop(rid, None)

    def unreferenced_shards(self) -> list[Path]:
        """Complete shard files that no run of the catalogue is stored in (superseded by --force, or removed)."""
        folder = self.store.shard_dir
        if not folder.is_dir():
            return []
        referenced = {self.store.path.parent / rel for rel in set(self.snapshot.locations().values())}
        return sorted(p for p in folder.glob("*.h5") if p not in referenced)

    def drop_unreferenced_shards(self) -> list[tuple[Path, int]]:
        """Publish a catalogue that lists only the shards its runs are stored in, then delete the other shard files.

        The same order as a commit: the new catalogue is on disk before any file goes, so a kill at any
        point leaves a catalogue whose every run resolves; files a kill leaves behind go at the next call.
        Returns the deleted (path, size in bytes).
        """
        self.commit()  # buffered runs first: they may supersede whole shards
        referenced = set(self.snapshot.locations().values())
        if [rel for rel in self.snapshot.shards if rel in referenced] != self.snapshot.shards:
            self._prune = True
            self.commit()
        victims = [(path, path.stat().st_size) for path in self.unreferenced_shards()]
        for i, (path, _) in enumerate(victims):
            path.unlink(missing_ok=True)
            if i == 0:
                _fault("gc-unlinked")
        if victims:
            _fsync(self.store.shard_dir, directory=True)
        return victims

    def add(self, record: dict[str, Any]) -> None:
        """Buffer a finished run (a worker record); commit when the batch is full.

        The record may come ``pack``ed from the worker; otherwise it is packed here. Raises ValueError if
        the record holds an array, diagnostic or metric that the recorded-data contract does not declare
        (it could not be written with its units).
        """
        _check_contract(record)
        record = pack(record)
        self._pending.append(record)
        self._pending_bytes += packed_bytes(record)
        self.maybe_commit()

    @property
    def _dirty(self) -> bool:
        return bool(self._pending or self._member_changes or self._spec_changes or self._removed or self._prune)

    def maybe_commit(self) -> bool:
        """Commit if the buffer holds max_runs runs or max_bytes, or is older than max_age seconds."""
        if not self._dirty:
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
    def commit(self, compact: bool | None = None) -> None:
        """Publish the buffered runs: write shard, fsync, rename; then append a catalogue log entry
        (temp file, fsync, rename), or compact the catalogue if the log is full (``compact``: force or
        forbid it)."""
        if not self._dirty and not compact:
            self._last_commit = time.monotonic()
            return
        if self.lock.fd is None:
            raise StoreError("commit() outside the writer context (the lock is not held)")
        _fault("commit")
        try:
            self._publish(compact)
        except OSError as exc:
            raise StoreWriteError(self, exc) from exc

    def _publish(self, force: bool | None) -> None:
        snap = self.snapshot
        generation = snap.generation + 1
        token = secrets.token_hex(4)
        records = {rec["run_id"]: rec for rec in self._pending}  # the latest record of a run wins
        shard_rel = None
        if records:
            shard_rel = f"{self.store.shard_dir.name}/{generation:06d}-{token}.h5"
            self._write_shard(self.store.path.parent / shard_rel, list(records.values()))
        entry = self._entry(generation, shard_rel, records)
        data = encode(entry)
        new = snap.after(entry, len(data))
        if self._prune:
            referenced = set(new.locations().values())
            entry["shards"] = [rel for rel in new.shards if rel in referenced]
            data = encode(entry)
            new = snap.after(entry, len(data))
        full = (new.entries > self.max_log or new.log_bytes > self.max_log_bytes or not self.store.path.exists())
        try:
            if force if force is not None else full:
                new = new.compacted()
                compact(self.store.path, new, token, _METRIC_COLUMN_ATTRS)
                self.compactions += 1
            else:
                append_entry(self.store.path, generation, data)
        except BaseException:
            if shard_rel and not self._published(generation):  # reclaim the unreferenced shard's space now
                (self.store.path.parent / shard_rel).unlink(missing_ok=True)
            raise
        # published; the state is updated at once so that a later failure cannot make this writer forget
        # (or delete) runs that a reader may already see
        self.snapshot = new
        self._status.update({rid: rec["status"] for rid, rec in records.items()})
        self._pending, self._member_changes, self._spec_changes, self._pending_bytes = [], {}, {}, 0
        self._removed, self._prune = set(), False
        self._last_commit = time.monotonic()
        self.commits += 1

    def _entry(self, generation: int, shard_rel: str | None, records: dict[str, dict[str, Any]]) -> dict[str, Any]:
        """The catalogue log entry of this commit (``catalogue.Snapshot.apply`` reads it)."""
        specs: dict[str, str | None] = dict(self._spec_changes)
        for study, rows in self._member_changes.items():
            if not rows and (study in self.snapshot.specs or study in specs):
                specs[study] = None  # a study without members (tsm rm) keeps no spec
        return {"generation": generation, "shard": shard_rel, "removed": sorted(self._removed),
                "rows": [index_row(rec, shard_rel) for rec in records.values()],
                "members": {study: [list(row) for row in rows] for study, rows in self._member_changes.items()},
                "specs": specs}

    def _published(self, generation: int) -> bool:
        """True unless the catalogue on disk is known to be older than ``generation``."""
        if entry_path(self.store.path, generation).exists():
            return True
        try:
            with h5py.File(self.store.path, "r") as f:
                return int(f.attrs.get("generation", 0)) >= generation
        except Exception:  # unknown: keep the shard (the next writer's cleanup decides)
            return self.store.path.exists() or log_dir(self.store.path).exists()

    def _write_shard(self, final: Path, records: list[dict[str, Any]]) -> None:
        final.parent.mkdir(parents=True, exist_ok=True)
        ignore = final.parent / ".gitignore"
        if not ignore.exists():
            ignore.write_text("# tsm result shards: data, not source\n*\n")

        def fill(f: h5py.File) -> None:
            f.create_dataset("contract", data=_CONTRACT, dtype=h5py.string_dtype())
            runs = f.create_group("runs")
            for rec in records:
                _write_run(runs.create_group(rec["run_id"]), rec)

        _publish(final.with_name(final.name + ".partial"), final, fill, "shard")
        _fsync(final.parent, directory=True)
        _fault("shard-renamed")


# The recorded-data contract: every dataset a shard holds, and every metric, is declared here.
_SERIES = by_name(SERIES)
_DIAGNOSTICS = by_name(DIAGNOSTICS)
_SCALARS = by_name((*METRICS, *FLOOR_METRICS, *BOUNDS_METRICS, *LIMIT_METRICS))
_METRIC_COLUMN_ATTRS = {f"metrics.{q.name}": {"units": q.unit, "description": q.description}
                        for q in _SCALARS.values()}


def _check_contract(rec: dict[str, Any]) -> None:
    layout = rec["packed"]["layout"] if "packed" in rec else {}
    names = {"arrays": rec.get("arrays") or layout.get("series", {}),
             "diagnostics": rec.get("diagnostics") or layout.get("diagnostics", {}),
             "metrics": rec.get("metrics") or {}}
    for part, known in (("arrays", _SERIES), ("diagnostics", _DIAGNOSTICS), ("metrics", _SCALARS)):
        unknown = sorted(set(names[part]) - set(known))
        if unknown:
            raise ValueError(f"run {rec['run_id']}: {part} {unknown} are not declared by the recorded-data contract "
                             f"(config.series.SERIES, sim.contract.DIAGNOSTICS, sim.metrics.METRICS, "
                             f"sim.contract.FLOOR_METRICS, BOUNDS_METRICS, LIMIT_METRICS); declare them there with "
                             "their units")


_TEXT = ("canonical", "status", "reason", "error", "traceback", "started", "finished", "host", "package_version",
         "git_commit", "diagnostics_error", "floor_error", "python")
# Written once per shard: what every declared name means and its units (a run's ``layout`` has its columns).
_CONTRACT = json.dumps({
    "series": {s.name: {"description": s.description, "units": list(s.units),
                        "units_by_controller": {k: list(v) for k, v in s.units_by_controller.items()}}
               for s in (*SERIES, *DIAGNOSTICS)},
    "metrics": {q.name: {"description": q.description, "units": q.unit} for q in _SCALARS.values()},
}, sort_keys=True)
_LEVEL = 1  # gzip level of the blocks (with the shuffle filter); see docs/pipeline.md for the choice
_CHUNK_BYTES = 1 << 20


def pack(rec: dict[str, Any]) -> dict[str, Any]:
    """The record with its arrays and diagnostics compressed into the shard's blocks (``packed``).

    The runner's workers call it, so the gzip work runs on the worker cores and the parent that writes
    the store only copies bytes. Raises ValueError for a name the recorded-data contract does not declare.
    """
    if "packed" in rec:
        return rec
    _check_contract(rec)
    out = {key: value for key, value in rec.items() if key not in ("arrays", "diagnostics")}
    controller = rec["config"]["controller"]["kind"]
    layout, blocks = {}, {}
    for part, key, declared in (("series", "arrays", _SERIES), ("diagnostics", "diagnostics", _DIAGNOSTICS)):
        layout[part] = _pack_part(part, rec.get(key) or {}, declared, controller, blocks)
    out["packed"] = {"layout": layout, "blocks": blocks}
    return out


def _pack_part(part: str, arrays: dict[str, Any], declared: dict, controller: str, blocks: dict[str, dict]
               ) -> dict[str, dict[str, Any]]:
    """Stack the arrays of one part into a (components, samples) block per (dtype, length), compressed into
    ``blocks``; return their layout: name -> dataset, first row, ndim, columns, units."""
    groups: dict[tuple[str, int], list[tuple[str, np.ndarray]]] = {}
    for name, arr in arrays.items():
        arr = np.asarray(arr)
        groups.setdefault((arr.dtype.str, len(arr)), []).append((name, arr))
    layout = {}
    for j, items in enumerate(groups.values()):
        dataset = part if j == 0 else f"{part}{j}"
        rows, first = [], 0
        for name, arr in items:
            columns, units = declared[name].layout(width(arr), controller)
            layout[name] = {"dataset": dataset, "row": first, "ndim": arr.ndim, "columns": list(columns),
                            "units": list(units)}
            rows.append(arr.reshape(len(arr), -1).T)
            first += len(columns)
        blocks[dataset] = _compress(np.concatenate(rows) if len(rows) > 1 else np.ascontiguousarray(rows[0]))
    return layout


def _compress(block: np.ndarray) -> dict[str, Any]:
    """A block as the chunks HDF5's shuffle + deflate filters would store (``write_direct_chunk`` takes them)."""
    if block.size < 512 or block.dtype.kind not in "fiub":
        return {"data": block}
    k, n = block.shape
    m = max(1, min(n, _CHUNK_BYTES // (k * block.itemsize)))
    chunks = []
    for start in range(0, n, m):
        part = block[:, start:start + m]
        if part.shape[1] < m:  # HDF5 stores an edge chunk at full size; the padding is never read
            part = np.concatenate([part, np.zeros((k, m - part.shape[1]), block.dtype)], axis=1)
        raw = np.ascontiguousarray(part).view(np.uint8).reshape(-1, block.itemsize).T  # the shuffle filter
        chunks.append(zlib.compress(raw.tobytes(), _LEVEL))
    return {"dtype": block.dtype.str, "shape": (k, n), "chunks": (k, m), "compressed": chunks}


def packed_bytes(rec: dict[str, Any]) -> int:
    return sum(b["data"].nbytes if "data" in b else sum(map(len, b["compressed"]))
               for b in rec["packed"]["blocks"].values())


def _write_run(group: h5py.Group, rec: dict[str, Any]) -> None:
    """One run group of a shard: a ``record`` (JSON: provenance, config, metrics and the ``layout`` of the
    arrays) and the packed blocks, one per part (series, diagnostics) and dtype, one row per component."""
    meta: dict[str, Any] = {"run_id": rec["run_id"], "config": json.dumps(rec["config"], sort_keys=True)}
    meta.update({key: str(rec[key]) for key in _TEXT if rec.get(key) is not None})
    meta.update({key: float(rec[key]) for key in ("t_stop", "sim_wall_time", "run_time") if rec.get(key) is not None})
    meta.update({key: int(rec[key]) for key in ("steps", "pid") if rec.get(key) is not None})
    meta["metrics"] = {name: float(value) for name, value in (rec.get("metrics") or {}).items()}
    meta["layout"] = rec["packed"]["layout"]
    for name, block in rec["packed"]["blocks"].items():
        if "data" in block:
            group.create_dataset(name, data=block["data"])
            continue
        ds = group.create_dataset(name, shape=tuple(block["shape"]), dtype=np.dtype(block["dtype"]),
                                  chunks=tuple(block["chunks"]), compression="gzip", compression_opts=_LEVEL,
                                  shuffle=True)
        m = block["chunks"][1]
        for i, data in enumerate(block["compressed"]):
            ds.id.write_direct_chunk((0, i * m), data)
    group.create_dataset("record", data=json.dumps(meta, sort_keys=True), dtype=h5py.string_dtype())
