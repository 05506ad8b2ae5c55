"""tsm-pipeline: reproduce and extend Galicki's kinematically optimal robust TSM control."""

from .api import simulate
from .result import SimulationResult
from .schemas import RunConfig

__version__ = "0.1.0"
__all__ = ["RunConfig", "SimulationResult", "simulate", "__version__"]
