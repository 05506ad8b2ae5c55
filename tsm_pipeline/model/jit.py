"""The compilation decorators of the numerical core.

- ``kernel``: a building block that takes parameter records (a model term, a control law, a phase
  of the step). numba inlines it into its caller, so the records and tuples it reads stay in
  registers: compiled as a separate function, every call would copy them through the stack.
- ``leaf``: a small scalar function of a few numbers (sig, norms, the entries of M, C, G). It is
  compiled once and LLVM's inliner puts it into its callers; inlining it in numba as well would
  only lengthen the compile (23 s cold instead of 55 s).
- ``entry``: a function Python calls that runs a loop (the simulator, the diagnostics, the torque
  floor); everything it calls ends up inlined into it.

All are cached on disk (``tsm_pipeline._jit_cache`` chooses where) and callable from Python. An entry that
closes over or takes a compiled function (the loop of a controller's law) is compiled once per function and
cached under that function's identity (``_stable_identity``).
``error_model="numpy"``: a division by zero gives inf/nan (which the simulator reports as a
diverged run) instead of raising, and spares the hot loop a branch per division. Under
NUMBA_DISABLE_JIT=1 the functions run as plain Python.
"""

import hashlib
from pathlib import Path

from numba import njit

from .. import _jit_cache  # noqa: F401  (before the first kernel: it chooses where the kernels are cached)


def _stable_identity(decorate):
    """``decorate`` (an njit decorator), giving each compiled function an identity that is the same in every process.

    numba keys a cached entry that takes a compiled function f as an argument by f's type, whose pickled form
    holds f's random per-process uuid: such an entry was saved but never found again, so every fresh
    interpreter (each worker) compiled the loop once more. Here the uuid is f's module, name and the hash of
    its source file, so the entry is found again, and a change of f's file (a controller outside the package,
    which the core hash of ``_jit_cache`` does not cover) gives a new key instead of a stale hit.
    """

    def decorated(fn):
        dispatcher = decorate(fn)
        source = Path(fn.__code__.co_filename)
        digest = hashlib.sha256(source.read_bytes()).hexdigest()[:16] if source.is_file() else "nofile"
        # a closure over compiled functions (the loop of one controller) is told apart by theirs
        captured = [getattr(c.cell_contents, "_uuid", "") for c in fn.__closure__ or ()]
        if hasattr(dispatcher, "_set_uuid"):  # numba internals; without them a fresh process only recompiles
            dispatcher._set_uuid(":".join(["tsm-pipeline", f"{fn.__module__}.{fn.__qualname__}", digest, *captured]))
        return dispatcher

    return decorated


kernel = _stable_identity(njit(cache=True, error_model="numpy", inline="always"))
leaf = _stable_identity(njit(cache=True, error_model="numpy"))
entry = _stable_identity(njit(cache=True, error_model="numpy"))
