"""The compilation decorators of the numerical core.

- ``kernel``: a building block that takes parameter records (a model term, a control law, a phase
  of the step). numba inlines it into its caller, so the records and tuples it reads stay in
  registers: compiled as a separate function, every call would copy them through the stack.
- ``leaf``: a small scalar function of a few numbers (sig, norms, the entries of M, C, G). It is
  compiled once and LLVM's inliner puts it into its callers; inlining it in numba as well would
  only lengthen the compile (23 s cold instead of 55 s).
- ``entry``: a function Python calls that runs a loop (the simulator, the diagnostics, the torque
  floor); everything it calls ends up inlined into it. ``borrowing_entry``: an entry compiled without
  numba's reference counting (``_nrt=False``), for a loop that allocates nothing and only reads and writes
  the arrays it is given: numba increfs and decrefs every array of a record each time a record is passed
  on, which costs the generic core's loop (``sim.serial_loop``, records of about 100 arrays) two thirds of
  its step at n = 3.

All are cached on disk (``tsm_pipeline._jit_cache`` chooses where) and callable from Python. An entry that
closes over or takes a compiled function (the loop of a controller's law) is compiled once per function and
cached under that function's identity (``_jit_cache.stable_identity``).
``error_model="numpy"``: a division by zero gives inf/nan (which the simulator reports as a
diverged run) instead of raising, and spares the hot loop a branch per division. Under
NUMBA_DISABLE_JIT=1 the functions run as plain Python.
"""

from numba import njit

# before the first kernel: it chooses where the kernels are cached, and gives each one a stable identity
from .._jit_cache import stable_identity

kernel = stable_identity(njit(cache=True, error_model="numpy", inline="always"))
leaf = stable_identity(njit(cache=True, error_model="numpy"))
entry = stable_identity(njit(cache=True, error_model="numpy"))
borrowing_entry = stable_identity(njit(cache=True, error_model="numpy", _nrt=False))
# an entry not cached on disk: the loop of a law defined outside the package (``sim.loop.loop_for``)
uncached_entry = njit(error_model="numpy")
