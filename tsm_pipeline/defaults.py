"""Where the command line and the API read and write by default, relative to the working directory.

Kept apart from the store and the report so that ``tsm --help`` names them without importing either.
"""

from __future__ import annotations

from pathlib import Path

DEFAULT_STORE = Path("store/results.h5")  # the result store
DEFAULT_REPORTS = Path("reports")  # the report's output folder
