"""tsm-pipeline: reproduce and extend Galicki's kinematically optimal robust TSM control."""

from .api import simulate
from .result import SimulationResult
from .schemas import RunConfig

__version__ = "0.1.0"
__all__ = ["RunConfig", "SimulationResult", "simulate", "__version__"]

# Pipeline (issue 3): declarative studies and the HDF5 result store.
from .store import ResultStore  # noqa: E402
from .study import Study, load_study, run_id  # noqa: E402

__all__ += ["ResultStore", "Study", "load_study", "run_id"]
