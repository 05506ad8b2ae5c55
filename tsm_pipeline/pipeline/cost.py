"""What a batch of runs will cost before it starts: compute time and store size.

Both are estimates from the configuration alone, meant as a guard against a typo such as
``t_final: 1e5``, not as a schedule:

- time: control steps x RK4 substeps x ``SECONDS_PER_STEP``, plus ``SECONDS_PER_RUN`` for the
  metrics, diagnostics and storing, divided over the workers. ``make bench`` measures 0.75-1.18 us
  per control step (one substep) on a quiet 2-core machine (README, "Speed"); 2 us leaves room for a
  machine that is shared, as this one is (3.6 us was seen under load).
- size: recorded samples x ``BYTES_PER_SAMPLE``, the uncompressed size of the time series (24
  float64 columns) and the 13 diagnostics columns of one sample, measured on a default run, scaled by
  the share of those columns the run's ``recording`` section stores. The store compresses with gzip, so
  the real size is smaller.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from ..config.schemas import RunConfig
from ..config.series import SERIES
from ..sim.contract import DIAGNOSTICS

SECONDS_PER_STEP = 2e-6
SECONDS_PER_RUN = 0.3
BYTES_PER_SAMPLE = 300
MAX_SECONDS = 3600.0  # more than this, or more than MAX_BYTES, needs `tsm run --yes`
MAX_BYTES = 5e9


@dataclass(frozen=True)
class Cost:
    """Estimated wall time [s] on ``jobs`` workers and store size [bytes] of a batch of runs."""

    seconds: float
    bytes: float
    runs: int

    @property
    def too_big(self) -> bool:
        return self.seconds > MAX_SECONDS or self.bytes > MAX_BYTES

    def describe(self) -> str:
        return f"about {_duration(self.seconds)} of computing and at most {_size(self.bytes)} of results"


def run_seconds(cfg: RunConfig) -> float:
    """Estimated compute time of one run [s] on one worker."""
    sim = cfg.simulation
    return sim.n_steps * sim.substeps * SECONDS_PER_STEP + SECONDS_PER_RUN


def run_bytes(cfg: RunConfig) -> float:
    """Upper estimate of one run's stored size [bytes] (before compression): ``BYTES_PER_SAMPLE`` per sample
    for a run that stores everything in float64, the stored columns' share of it under ``recording``."""
    sim = cfg.simulation
    return (sim.n_steps // sim.record_every + 1) * BYTES_PER_SAMPLE * stored_share(cfg)


_COLUMNS = {s.name: len(s.columns) for s in SERIES}
_ALL_COLUMNS = sum(_COLUMNS.values()) + len(DIAGNOSTICS)


def stored_share(cfg: RunConfig) -> float:
    """The fraction of a full float64 sample that ``cfg.recording`` keeps (1 at the defaults; t stays float64)."""
    rec = cfg.recording
    names = rec.stored_series()
    narrow = 0.5 if rec.dtype == "float32" else 1.0
    cols = sum(_COLUMNS[n] * (1.0 if n == "t" else narrow) for n in names)
    cols += len(DIAGNOSTICS) * narrow if rec.diagnostics else 0.0
    return cols / _ALL_COLUMNS


def estimate(configs: Iterable[RunConfig], jobs: int = 1) -> Cost:
    """The cost of computing ``configs`` on ``jobs`` workers: the work shared evenly, but never less than
    the longest run."""
    total = longest = size = 0.0
    n = 0
    for cfg in configs:
        seconds = run_seconds(cfg)
        total += seconds
        longest = max(longest, seconds)
        size += run_bytes(cfg)
        n += 1
    return Cost(max(total / max(jobs, 1), longest), size, n)


def _duration(seconds: float) -> str:
    if seconds >= 86400:
        return f"{seconds / 86400:.3g} days"
    if seconds >= 3600:
        return f"{seconds / 3600:.3g} h"
    if seconds >= 60:
        return f"{seconds / 60:.3g} min"
    return f"{seconds:.2g} s"


def _size(n: float) -> str:
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n:.0f} B"
