"""tsm-pipeline: reproduce and extend Galicki's kinematically optimal robust TSM control.

The names below are imported when first used (PEP 562), so a command that needs only part of the
package (``tsm --help``, ``tsm report``) does not import the rest: numba and the compiled core above all.
"""

from __future__ import annotations

from typing import Any

from ._version import __version__ as __version__

__all__ = ["ResultStore", "RunConfig", "SimulationResult", "Study", "__version__", "load_study", "row_units", "run_id",
           "simulate"]


def __getattr__(name: str) -> Any:
    # Plain import statements, not importlib: tests/test_architecture.py reads every edge of the import graph.
    if name == "ResultStore":
        from .store import ResultStore as value
    elif name == "RunConfig":
        from .config.schemas import RunConfig as value
    elif name == "SimulationResult":
        from .sim.result import SimulationResult as value
    elif name == "Study":
        from .pipeline.study import Study as value
    elif name == "load_study":
        from .pipeline.study import load_study as value
    elif name == "row_units":
        from .config.fields import row_units as value
    elif name == "run_id":
        from .config.identity import run_id as value
    elif name == "simulate":
        from .sim.simulate import simulate as value
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
