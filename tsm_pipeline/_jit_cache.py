"""Where numba caches the compiled core: once per machine and core version, shared by every clone.

numba's default puts the machine code of a ``cache=True`` function in ``__pycache__`` next to its
source, so each clone compiles the whole core again, and it keys an entry by that one source file:
a cached loop that inlined a kernel from another module is not recompiled when that module changes.

Here every kernel of the package is cached under

    <root>/<core hash>/<subpackage>/...

- root: ``$TSM_NUMBA_CACHE_DIR``, else ``$NUMBA_CACHE_DIR``, else ``$XDG_CACHE_HOME/tsm-pipeline/numba``
  (``~/.cache/tsm-pipeline/numba``);
- core hash: of the source of every module that defines kernels (``CORE_SOURCES``), the numba
  version and the Python version. Any change to any of them selects a fresh directory, so nothing
  stale is loaded; clones with the same core share one directory, as the locator below keys entries
  by their path inside the package, not on disk.

``model/jit.py`` (the decorators every kernel is defined with) imports this module first. If numba's
cache internals change, the fallback is numba's own ``NUMBA_CACHE_DIR`` set to the same directory
(still one per core version, but keyed by each clone's path).
"""

from __future__ import annotations

import functools
import hashlib
import os
import sys
from pathlib import Path

import numba

PACKAGE = Path(__file__).resolve().parent
# The modules that define kernels (``model.jit.kernel``); tests/test_jit_cache.py keeps this list true.
CORE_SOURCES = ("model/*.py", "control/*.py", "sim/loop.py", "sim/diagnostics.py", "sim/floor.py", "sim/serial_loop.py",
                "sim/serial_diagnostics.py", "sim/bounds_estimate.py")


def core_sources(package: Path = PACKAGE) -> list[Path]:
    """The source files whose content keys the cache directory, sorted."""
    return sorted({p for pattern in CORE_SOURCES for p in package.glob(pattern)})


def core_hash(package: Path = PACKAGE) -> str:
    """Hash of the core's source files (path inside the package and content), numba and Python versions."""
    h = hashlib.sha256(f"numba {numba.__version__} python {sys.version}".encode())
    for path in core_sources(package):
        h.update(path.relative_to(package).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def cache_root() -> Path:
    """The per-machine root of the cache (module docstring)."""
    for var in ("TSM_NUMBA_CACHE_DIR", "NUMBA_CACHE_DIR"):
        if os.environ.get(var):
            return Path(os.environ[var]).expanduser()
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "tsm-pipeline" / "numba"


CACHE_DIR = cache_root() / core_hash()


def stale_cache_dirs(root: Path | None = None, current: Path | None = None) -> list[tuple[Path, int]]:
    """(directory, size in bytes) of every other core version's cache under ``root`` (``tsm gc --compiled-cache``).

    Only directories named like a core hash (16 hex digits) are listed, so a root shared with other
    files loses nothing else; the current version's directory (``current``, default CACHE_DIR) stays.
    """
    root = cache_root() if root is None else root
    current = CACHE_DIR if current is None else current
    if not root.is_dir():
        return []
    out = []
    for d in sorted(root.iterdir()):
        if d.is_dir() and not d.is_symlink() and d != current and len(d.name) == 16 and _is_hex(d.name):
            out.append((d, sum(f.stat().st_size for f in d.rglob("*") if f.is_file())))
    return out


def _is_hex(text: str) -> bool:
    return all(c in "0123456789abcdef" for c in text)


def _install() -> None:
    try:
        from numba.core.caching import CacheImpl, _CacheLocator, _SourceFileBackedLocatorMixin
    except ImportError:  # numba moved its internals: its own per-path user cache, same directory
        os.environ["NUMBA_CACHE_DIR"] = str(CACHE_DIR)
        numba.config.CACHE_DIR = str(CACHE_DIR)
        return

    class PackageLocator(_SourceFileBackedLocatorMixin, _CacheLocator):
        """Caches a function of this package under CACHE_DIR by its path inside the package."""

        def __init__(self, py_func, py_file):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            self._cache_path = str(CACHE_DIR / Path(py_file).resolve().parent.relative_to(PACKAGE))

        def get_cache_path(self) -> str:
            return self._cache_path

        @classmethod
        def from_function(cls, py_func, py_file):
            if not Path(py_file).resolve().is_relative_to(PACKAGE):
                return None  # not ours: numba's usual locators
            return super().from_function(py_func, py_file)

    if not any(c.__name__ == PackageLocator.__name__ for c in CacheImpl._locator_classes):
        CacheImpl._locator_classes.insert(0, PackageLocator)


@functools.cache
def _file_digest(path: str) -> str:
    source = Path(path)
    return hashlib.sha256(source.read_bytes()).hexdigest()[:16] if source.is_file() else "nofile"


def stable_identity(decorate):
    """``decorate`` (an njit decorator), giving each compiled function an identity that is the same in every process.

    numba keys a cached entry that takes or closes over a compiled function f (the loop of one controller closes
    over its law) by f's pickled form, which holds f's random per-process uuid: such an entry was saved but never
    found again, so every fresh interpreter (each worker) compiled the loop once more. Here the uuid is f's
    module, name and the hash of its source file (and, for a closure, the identities of the compiled functions it
    holds), so the entry is found again, and a change of f's file (a controller outside the package, which the
    core hash does not cover) gives a new key instead of a stale hit. numba internals: without ``_set_uuid`` a
    fresh process only compiles again.
    """

    def decorated(fn):
        dispatcher = decorate(fn)
        captured = [getattr(c.cell_contents, "_uuid", "") for c in fn.__closure__ or ()]
        if hasattr(dispatcher, "_set_uuid"):  # not under NUMBA_DISABLE_JIT (a plain function)
            key = ["tsm-pipeline", f"{fn.__module__}.{fn.__qualname__}", _file_digest(fn.__code__.co_filename)]
            dispatcher._set_uuid(":".join([*key, *captured]))
        return dispatcher

    return decorated


_install()
