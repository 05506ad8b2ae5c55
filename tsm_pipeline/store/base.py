"""Base of the result store: its layout constants, errors, fault points and the catalogue opener.

The reader, the writer and the lock all build on this module and on nothing of each other.
"""

from __future__ import annotations

import errno
import os
import signal
from pathlib import Path

import h5py

from ..defaults import DEFAULT_STORE

# 2: datasets carry the recorded-data contract's columns/units/description attributes, metrics are
# scalar datasets, and the baseline's epsilon is controller.epsilon_R (issue 8). Run ids did not change.
# 3: a run is a JSON record plus one 2-D block per part (series, diagnostics) and dtype; the catalogue is
# a base file plus an append-only log of commits, and runs are found by the index's shard column (no
# ExternalLinks) (issue 13). Run ids did not change.
STORE_FORMAT = 3
COMPLETE = ("ok", "diverged")


class StoreError(RuntimeError):
    """A store that cannot be opened, read or written; the message says what to do."""


class StoreLocked(StoreError):
    """Another process holds the store's writer lock."""


class StoreWriteError(StoreError):
    """A commit failed (disk full, I/O error); the published catalogue and every earlier run are untouched."""

    def __init__(self, writer, exc: OSError):
        self.errno = exc.errno
        reason = f"{os.strerror(exc.errno)} (errno {exc.errno})" if exc.errno else str(exc)
        super().__init__(
            f"writing the result store {writer.store.path} failed: {reason}. The store is unchanged: "
            f"the {writer.committed} runs committed before are intact, and the {len(writer._pending)} runs of this "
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
            raise StoreError(f"{path} has store format {fmt}: it was written by an older tsm-pipeline; move it aside "
                             "and run `tsm run ...` again (run ids are unchanged). This tsm-pipeline reads format "
                             f"{STORE_FORMAT} only. Nothing was changed.")
    except BaseException:
        f.close()
        raise
    return f


