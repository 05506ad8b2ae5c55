"""Figures as jobs: drawn from explicit data, skipped when that data is unchanged, rendered in parallel.

A section does not draw; it asks ``Context.figure(stem, draw, *args)`` for a figure, where ``draw``
is a module-level function that builds a matplotlib figure from ``args`` (arrays, frames, numbers,
text) alone. ``render`` then

- hashes each job's inputs (the draw function's name, its arguments' bytes, and the source of this
  package's report modules, so a code change redraws everything) and skips a figure whose PNG (and
  PDF, if asked for) exists with the same hash in ``figures/.inputs.json``;
- draws the others while the sections are still being built (``Drawing``): in a process pool forked at
  the first figure to draw (the store opens each file per read, so none is open then; each process ends
  with this one, even after kill -9), or in this process with ``processes=1``.
"""

from __future__ import annotations

import concurrent.futures as cf
import hashlib
import json
import multiprocessing
import os
import pickle
import shutil
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.ticker import NullLocator

from ..pipeline.lifetime import die_with_parent
from .style import report_style, save

MANIFEST = ".inputs.json"
_HERE = Path(__file__).resolve().parent


@dataclass(frozen=True, eq=False)
class FigureJob:
    """One figure: ``draw(*args, **kwargs)`` returns a matplotlib Figure, saved as ``stem.png`` (and .pdf)."""

    stem: str
    draw: Callable[..., Any]
    args: tuple = ()
    kwargs: dict = field(default_factory=dict)


@dataclass
class RenderStats:
    """What ``render`` did: figures drawn, figures skipped (unchanged inputs), worker processes used."""

    drawn: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    processes: int = 1


def _feed(h, obj: Any) -> None:
    """Hash ``obj`` by value: arrays and frames by their bytes, containers recursively, the rest by repr."""
    if isinstance(obj, pd.DataFrame):
        h.update(b"frame")
        _feed(h, list(map(str, obj.columns)))
        _feed(h, obj.index.to_numpy())
        for col in obj.columns:
            _feed(h, obj[col].to_numpy())
    elif isinstance(obj, pd.Series):
        h.update(b"series")
        _feed(h, obj.index.to_numpy())
        _feed(h, obj.to_numpy())
    elif isinstance(obj, np.ndarray):
        if obj.dtype == object:
            _feed(h, obj.tolist())
        else:
            h.update(f"array{obj.dtype}{obj.shape}".encode())
            h.update(np.ascontiguousarray(obj).tobytes())
    elif isinstance(obj, dict):
        h.update(b"dict")
        for key in sorted(obj, key=repr):
            _feed(h, key)
            _feed(h, obj[key])
    elif isinstance(obj, list | tuple):
        h.update(f"seq{len(obj)}".encode())
        for item in obj:
            _feed(h, item)
    elif callable(obj):
        h.update(f"fn{obj.__module__}.{obj.__qualname__}".encode())
    else:
        h.update(f"{type(obj).__name__}:{obj!r}".encode())


def code_digest() -> str:
    """sha256 of the report modules' source and the matplotlib version: any change redraws every figure."""
    h = hashlib.sha256(matplotlib.__version__.encode())
    for path in sorted(_HERE.glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def job_digest(job: FigureJob, code: str) -> str:
    """The content hash of a job's inputs (with ``code``, the report's ``code_digest``)."""
    h = hashlib.sha256(code.encode())
    _feed(h, (job.stem, job.draw, job.args, job.kwargs))
    return h.hexdigest()


def _thin_log_ticks(fig) -> None:
    """No minor ticks on log axes spanning more than two decades: drawing their hundreds of tick artists (and
    laying them out) is most of a figure's cost, and the labelled decades say enough."""
    for ax in fig.axes:
        for axis, lim in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())):
            lo, hi = sorted(lim)
            if axis.get_scale() == "log" and lo > 0 and hi / lo > 100:
                axis.set_minor_locator(NullLocator())


def _draw(job: FigureJob, fig_dir: Path, pdf: bool) -> str:
    """Draw one job in the report style and save it; runs in a worker process or in this one."""
    with report_style():
        fig = job.draw(*job.args, **job.kwargs)
        _thin_log_ticks(fig)
        save(fig, fig_dir, job.stem, pdf=pdf)
    return job.stem


def _read_manifest(fig_dir: Path) -> dict[str, str]:
    try:
        return json.loads((fig_dir / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


def _done(fig_dir: Path, stem: str, pdf: bool) -> bool:
    return (fig_dir / f"{stem}.png").exists() and (not pdf or (fig_dir / f"{stem}.pdf").exists())


def _reuse(stem: str, previous: Path, fig_dir: Path, pdf: bool) -> None:
    """Put the published ``stem`` figure into the staging ``fig_dir``: a hard link (no copy), or a copy where the
    file system has none."""
    for suffix in (".png", ".pdf") if pdf else (".png",):
        src, dst = previous / f"{stem}{suffix}", fig_dir / f"{stem}{suffix}"
        try:
            os.link(src, dst)
        except OSError:
            shutil.copy2(src, dst)


class Drawing:
    """Draws figures as the sections ask for them, so drawing overlaps the building of the sections.

    ``submit`` each job when it is asked for: a job whose inputs are unchanged since the last build is
    taken from it, a changed one goes to the pool at once (its inputs are hashed and pickled then, so a
    later change to them has no effect); ``finish`` waits for the drawing and writes the manifest. Use it
    as a context manager: leaving it on an error stops the pool. Arguments as for ``render``.
    """

    def __init__(self, fig_dir: Path, pdf: bool = False, processes: int | None = None,
                 previous: Path | None = None):
        fig_dir.mkdir(parents=True, exist_ok=True)
        self.fig_dir, self.pdf = fig_dir, pdf
        self.previous = fig_dir if previous is None else previous
        self.workers = processes or min(os.cpu_count() or 1, 4)
        self._code = code_digest()
        self._old = _read_manifest(self.previous)
        self._digests: dict[str, str] = {}
        self._here: list[FigureJob] = []  # drawn in this process, by finish
        self._futures: list[cf.Future] = []
        self._pool: cf.ProcessPoolExecutor | None = None
        self.stats = RenderStats()

    def submit(self, job: FigureJob) -> None:
        """Take ``job`` from the last build if its inputs are unchanged, else start drawing it."""
        digest = self._digests[job.stem] = job_digest(job, self._code)
        if self._old.get(job.stem) == digest and _done(self.previous, job.stem, self.pdf):
            if self.previous != self.fig_dir:
                _reuse(job.stem, self.previous, self.fig_dir, self.pdf)
            self.stats.skipped.append(job.stem)
        elif self.workers > 1:
            self._futures.append(self._start_pool().submit(_draw_pickled, pickle.dumps(job), self.fig_dir, self.pdf))
        else:
            self._here.append(job)

    def _start_pool(self) -> cf.ProcessPoolExecutor:
        if self._pool is None:
            method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
            self._pool = cf.ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context(method),
                                                initializer=die_with_parent, initargs=(os.getpid(),))
            self.stats.processes = self.workers
        return self._pool

    def finish(self) -> RenderStats:
        """Wait for every figure, record the input hashes in the manifest; return what was drawn and skipped."""
        self.stats.drawn = [f.result() for f in self._futures] + [_draw(j, self.fig_dir, self.pdf) for j in self._here]
        self.close()
        keep = {stem: digest for stem, digest in {**self._old, **self._digests}.items()
                if _done(self.fig_dir, stem, self.pdf)}
        tmp = self.fig_dir / f"{MANIFEST}.tmp"
        tmp.write_text(json.dumps(keep, indent=0, sort_keys=True), encoding="utf-8")
        os.replace(tmp, self.fig_dir / MANIFEST)
        return self.stats

    def close(self) -> None:
        """Stop the pool (figures not started yet are cancelled)."""
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
            self._pool = None

    def __enter__(self) -> Drawing:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _draw_pickled(job: bytes, fig_dir: Path, pdf: bool) -> str:
    return _draw(pickle.loads(job), fig_dir, pdf)


def render(jobs: list[FigureJob], fig_dir: Path, pdf: bool = False, processes: int | None = None,
           previous: Path | None = None) -> RenderStats:
    """Draw every job whose inputs changed since the last build; take the others from that build.

    Parameters
    ----------
    jobs : the figures of the report (stems unique).
    fig_dir : where the figures go; ``.inputs.json`` there records each figure's input hash.
    pdf : also write ``stem.pdf`` beside each PNG.
    processes : worker processes (default: the CPUs, at most 4); 1 draws in this process.
    previous : the published ``figures/`` folder of the last build, when ``fig_dir`` is a staging folder (see
        ``output.staging``): an unchanged figure is linked from there instead of drawn. None: ``fig_dir`` itself.
    """
    with Drawing(fig_dir, pdf, processes, previous) as drawing:
        for job in jobs:
            drawing.submit(job)
        return drawing.finish()
