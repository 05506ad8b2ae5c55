"""tsm-pipeline: reproduce and extend Galicki's kinematically optimal robust TSM control."""

from .api import simulate
from .result import SimulationResult
from .schemas import RunConfig
from .store import ResultStore
from .study import Study, load_study, run_id

__version__ = "0.1.0"
__all__ = ["ResultStore", "RunConfig", "SimulationResult", "Study", "__version__", "load_study", "run_id", "simulate"]
