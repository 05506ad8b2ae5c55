"""Figures as jobs: drawn from explicit data, skipped when that data is unchanged, rendered in parallel.

A section does not draw; it asks ``Context.figure(stem, draw, *args)`` for a figure, where ``draw``
is a module-level function that builds a matplotlib figure from ``args`` (arrays, frames, numbers,
text) alone. ``render`` then

- hashes each job's inputs (the draw function's name, its arguments' bytes, and the source of this
  package's report modules, so a code change redraws everything) and skips a figure whose PNG (and
  PDF, if asked for) exists with the same hash in ``figures/.inputs.json``;
- draws the others in a process pool (forked after every input was read: no HDF5 file is open; each
  process ends with this one, even after kill -9) or, for a few figures, in this process.
"""

from __future__ import annotations

import concurrent.futures as cf
import hashlib
import json
import multiprocessing
import os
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
    fig_dir.mkdir(parents=True, exist_ok=True)
    previous = fig_dir if previous is None else previous
    code = code_digest()
    old = _read_manifest(previous)
    digests = {job.stem: job_digest(job, code) for job in jobs}
    todo = []
    for job in jobs:
        if old.get(job.stem) != digests[job.stem] or not _done(previous, job.stem, pdf):
            todo.append(job)
        elif previous != fig_dir:
            _reuse(job.stem, previous, fig_dir, pdf)
    drawn = {job.stem for job in todo}
    stats = RenderStats(skipped=[job.stem for job in jobs if job.stem not in drawn])
    workers = min(processes or min(os.cpu_count() or 1, 4), len(todo))
    if workers > 1 and len(todo) >= 4:  # a pool pays off only for a few figures or more
        stats.processes = workers
        method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
        with cf.ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context(method),
                                    initializer=die_with_parent, initargs=(os.getpid(),)) as pool:
            stats.drawn = list(pool.map(_draw, todo, [fig_dir] * len(todo), [pdf] * len(todo)))
    else:
        stats.drawn = [_draw(job, fig_dir, pdf) for job in todo]
    keep = {stem: digest for stem, digest in {**old, **digests}.items() if _done(fig_dir, stem, pdf)}
    tmp = fig_dir / f"{MANIFEST}.tmp"
    tmp.write_text(json.dumps(keep, indent=0, sort_keys=True), encoding="utf-8")
    os.replace(tmp, fig_dir / MANIFEST)
    return stats
