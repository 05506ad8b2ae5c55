"""Atomic publication of a file (an HDF5 file built in memory, or plain bytes): write, fsync, rename."""

from __future__ import annotations

import os
import secrets
from collections.abc import Callable
from pathlib import Path

import h5py

from .base import STORE_FORMAT, _fault, _fsync


def _publish(tmp: Path, final: Path, fill: Callable[[h5py.File], None], fault: str) -> None:
    """Build an HDF5 file in memory with ``fill``, write it to ``tmp``, fsync it and rename it to ``final``.

    ``final`` appears complete or not at all (rename is atomic); on any failure ``tmp`` is removed (the
    writer holds the lock, so nobody else can be writing it). Fault points for the kill tests: ``fault``
    half-way through the bytes and ``<fault>-written`` before the rename.
    """
    with _memory_file() as f:
        f.attrs["format"] = STORE_FORMAT
        fill(f)
        image = _image(f)
    _publish_bytes(tmp, final, image, fault)


def _publish_bytes(tmp: Path, final: Path, data: bytes, fault: str) -> None:
    """Write ``data`` to ``tmp``, fsync it and rename it to ``final`` (fault points as ``_publish``)."""
    try:
        _write_bytes(tmp, data, fault)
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

