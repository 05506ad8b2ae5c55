"""The catalogue of a store: a compacted base file plus an append-only log of the commits since.

The base (``results.h5``) holds the run index, the study members, the shard list and the study specs
as of its ``generation``. Every later commit adds one small immutable file ``results.h5.log/<generation>.json``
(the index rows of its runs, the runs it removed, the studies whose members or spec it changed, the
shard it wrote), so a commit's cost does not grow with the store. Now and then the writer folds the
log into a new base (``compact``): it writes the whole catalogue to a temporary file, fsyncs it,
``os.replace``s it over the old base and only then deletes the log files the new base includes.

A snapshot is the base plus the log files numbered base generation + 1, + 2, ... without a gap. A
reader that meets a gap (a compaction removed files it had listed) starts over, so it always sees
a state that some commit published.
"""

from __future__ import annotations

import json
import os
import socket
import time
from collections.abc import Collection
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from .base import StoreError, _fault, _fsync, _open_catalogue
from .publish import _publish, _publish_bytes
from .table import Table

_ENTRY_SUFFIX = ".json"


def log_dir(path: Path) -> Path:
    """The folder of the catalogue log next to the base ``path``."""
    return path.with_name(path.name + ".log")


def entry_path(path: Path, generation: int) -> Path:
    return log_dir(path) / f"{generation:09d}{_ENTRY_SUFFIX}"


def log_entries(path: Path) -> list[tuple[int, Path]]:
    """(generation, file) of every published log file, oldest first (temporary files left out)."""
    folder = log_dir(path)
    try:
        names = os.listdir(folder)
    except FileNotFoundError:
        return []
    out = [(int(n[: -len(_ENTRY_SUFFIX)]), folder / n) for n in names
           if n.endswith(_ENTRY_SUFFIX) and n[: -len(_ENTRY_SUFFIX)].isdigit()]
    return sorted(out)


class Snapshot:
    """One published state of the catalogue: the base's tables and the log entries applied on top.

    The entries are kept as an overlay (runs added, runs dropped, studies whose members were set) so
    that applying one costs what the entry holds, not what the store holds; ``runs_table`` and
    ``members_table`` build the full tables.
    """

    def __init__(self, generation: int = 0, runs: Table | None = None, members: Table | None = None,
                 shards: list[str] | None = None, specs: dict[str, str] | None = None):
        self.base_generation = self.generation = generation
        self.base_runs, self.base_members = runs or Table(), members or Table()
        self.shards: list[str] = list(shards or [])
        self.specs: dict[str, str] = dict(specs or {})  # study -> its spec as JSON
        self.added: dict[str, dict[str, Any]] = {}  # run id -> index row committed since the base (in commit order)
        self.replaced: set[str] = set()  # base run ids that a later entry removed or re-added
        self.dropped: dict[str, int] = {}  # run id -> generation of the last entry that removed it
        self.studies: dict[str, tuple[int, list[tuple[str, str, int]]]] = {}  # study -> (generation, members) set
        self.entries = 0
        self.log_bytes = 0
        self._base_shard: dict[str, str] | None = None

    # entries ---------------------------------------------------------------------------------
    def apply(self, entry: dict[str, Any], size: int = 0) -> None:
        """Apply one log entry (the writer's ``_entry``) in place."""
        g = int(entry["generation"])
        if g != self.generation + 1:
            raise StoreError(f"catalogue log entry {g} does not follow generation {self.generation}")
        for rid in entry.get("removed", ()):
            self.added.pop(rid, None)
            self.replaced.add(rid)
            self.dropped[rid] = g
        for row in entry.get("rows", ()):
            rid = row["run_id"]
            self.added.pop(rid, None)  # a re-added run moves to the end, as a rewritten table would have it
            self.added[rid] = row
            self.replaced.add(rid)
        for study, rows in entry.get("members", {}).items():
            self.studies.pop(study, None)
            self.studies[study] = (g, [(str(r), str(c), int(k)) for r, c, k in rows])
        for study, text in entry.get("specs", {}).items():
            if text is None:
                self.specs.pop(study, None)
            else:
                self.specs[study] = text
        if entry.get("shard"):
            self.shards.append(entry["shard"])
        if entry.get("shards") is not None:
            self.shards = list(entry["shards"])
        self.generation = g
        self.entries += 1
        self.log_bytes += size

    def after(self, entry: dict[str, Any], size: int = 0) -> Snapshot:
        """A new snapshot: this one with ``entry`` (``size`` bytes in the log) applied; this one is unchanged."""
        new = Snapshot.__new__(Snapshot)
        new.__dict__.update(self.__dict__)
        new.shards, new.specs, new.added = list(self.shards), dict(self.specs), dict(self.added)
        new.replaced, new.dropped, new.studies = set(self.replaced), dict(self.dropped), dict(self.studies)
        new.apply(entry, size)
        return new

    def compacted(self) -> Snapshot:
        """The same state as a base without log entries (what ``compact`` writes)."""
        return Snapshot(self.generation, self.runs_table(), self.members_table(), self.shards, self.specs)

    # views -----------------------------------------------------------------------------------
    def runs_table(self) -> Table:
        base = self.base_runs
        if self.replaced and base.n:
            keep = _not_in(base.column("run_id"), self.replaced)
            base = base.take(np.flatnonzero(keep))
        return base.append(list(self.added.values()))

    def members_table(self) -> Table:
        base = self.base_members
        if base.n and (self.studies or self.dropped):
            keep = _not_in(base.column("study"), self.studies) & _not_in(base.column("run_id"), self.dropped)
            base = base.take(np.flatnonzero(keep))
        return base.append([{"run_id": rid, "study": study, "case": case, "replicate": rep}
                            for study, (g, rows) in self.studies.items() for rid, case, rep in rows
                            if self.dropped.get(rid, -1) < g])

    def members_of(self, study: str) -> list[tuple[str, str, int]]:
        """The (run_id, case, replicate) rows of ``study``."""
        if study in self.studies:
            g, rows = self.studies[study]
            return [row for row in rows if self.dropped.get(row[0], -1) < g]
        m = self.base_members
        rows = zip(*(m.column(c) for c in ("run_id", "study", "case", "replicate")), strict=True)
        return [(rid, case, rep) for rid, st, case, rep in rows if st == study and rid not in self.dropped]

    def locations(self) -> dict[str, str]:
        """run id -> the shard (relative to the catalogue's folder) that holds it."""
        if self._base_shard is None:
            b = self.base_runs
            self._base_shard = dict(zip(b.column("run_id"), b.column("shard"), strict=True))
        out = {rid: shard for rid, shard in self._base_shard.items() if rid not in self.replaced}
        out.update({rid: row["shard"] for rid, row in self.added.items()})
        return out


def _not_in(values: list[Any], names: Collection[str]) -> np.ndarray:
    """Boolean mask: which ``values`` are not in ``names`` (a hash lookup each: np.isin on object arrays sorts
    them, 0.2 s for a base of 8000 run ids)."""
    return np.fromiter((v not in names for v in values), bool, len(values))


# --- reading --------------------------------------------------------------------------------------


def encode(entry: dict[str, Any]) -> bytes:
    return json.dumps(entry, default=_plain).encode()  # key order kept: it is the column order


def _plain(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"cannot store {type(value).__name__} in the catalogue log")


def read_base(f: h5py.File) -> Snapshot:
    return Snapshot(
        int(f.attrs.get("generation", 0)), Table.from_h5(f.get("index/runs")), Table.from_h5(f.get("index/members")),
        list(f["meta/shards"].asstr()[()]) if "meta/shards" in f else [],
        json.loads(f["meta/studies"].asstr()[()]) if "meta/studies" in f else {})


def read_snapshot(path: Path, attempts: int = 100) -> Snapshot:
    """The current snapshot of the store at ``path`` (StoreError if there is no readable catalogue).

    The base must be the same file before and after the log is read: a compaction in between may have
    deleted log files this reader needed (a gap, or a base older than the state it saw a moment ago).
    """
    for _ in range(attempts):
        before = _stamp(path)
        with _open_catalogue(path) as f:  # an open file stays readable if a compaction replaces it
            snap = read_base(f)
        if _apply_log(snap, path) and _stamp(path) == before:
            return snap
        time.sleep(0.01)  # a compaction raced this reader: start over
    raise StoreError(f"the catalogue of {path} kept changing while it was read ({attempts} attempts); try again")


def _stamp(path: Path) -> tuple[int, int, int] | None:
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return None
    return st.st_ino, st.st_mtime_ns, st.st_size


def _apply_log(snap: Snapshot, path: Path) -> bool:
    """Apply the log files after the base's generation; False if one is missing (a compaction raced)."""
    for generation, file in log_entries(path):
        if generation <= snap.generation:
            continue  # folded into this base by a compaction that was killed before deleting it
        if generation != snap.generation + 1:
            return False
        try:
            data = file.read_bytes()
        except FileNotFoundError:
            return False
        snap.apply(json.loads(data), len(data))
    return True


def state_key(path: Path) -> tuple:
    """Changes whenever a commit is published (the base is replaced or a log file appears or goes)."""
    st = os.stat(path)
    return st.st_ino, st.st_mtime_ns, st.st_size, tuple(g for g, _ in log_entries(path))


# --- writing --------------------------------------------------------------------------------------


def append_entry(path: Path, generation: int, data: bytes) -> None:
    """Publish ``data`` (an encoded entry) as the log file of ``generation``: temp file, fsync, rename, fsync of
    the folder."""
    folder = log_dir(path)
    folder.mkdir(exist_ok=True)
    final = entry_path(path, generation)
    _publish_bytes(folder / f".{final.stem}.{os.getpid()}.tmp", final, data, "log")
    _fsync(folder, directory=True)
    _fault("log-renamed")


def compact(path: Path, snap: Snapshot, token: str, column_attrs: dict[str, dict[str, str]]) -> None:
    """Write ``snap`` as the new base (temp file, fsync, os.replace), then delete the log files it folds in."""
    path.parent.mkdir(parents=True, exist_ok=True)
    runs, members = snap.runs_table(), snap.members_table()

    def fill(f: h5py.File) -> None:
        f.attrs["generation"] = snap.generation
        f.attrs["updated"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
        f.attrs["writer"] = f"{socket.gethostname()} pid {os.getpid()}"
        runs.to_h5(f.create_group("index/runs"), column_attrs)
        members.to_h5(f.create_group("index/members"))
        f.create_dataset("meta/shards", data=np.asarray(snap.shards, dtype=object), dtype=h5py.string_dtype())
        if snap.specs:
            f.create_dataset("meta/studies", data=json.dumps(snap.specs, sort_keys=True), dtype=h5py.string_dtype())

    _publish(path.with_name(f".{path.name}.{token}.tmp.h5"), path, fill, "catalogue")
    _fsync(path.parent, directory=True)
    _fault("catalogue-replaced")
    prune_log(path, snap.generation)


def prune_log(path: Path, generation: int) -> None:
    """Delete the log files up to ``generation`` (a base of that generation is on disk) and temp files."""
    folder = log_dir(path)
    if not folder.is_dir():
        return
    gone = 0
    for name in os.listdir(folder):
        stem = name[: -len(_ENTRY_SUFFIX)]
        if name.endswith(".tmp") or (name.endswith(_ENTRY_SUFFIX) and stem.isdigit() and int(stem) <= generation):
            (folder / name).unlink(missing_ok=True)
            gone += 1
            if gone == 1:
                _fault("log-pruned")
    if gone:
        _fsync(folder, directory=True)
