"""Running a study's ``search:`` block against the store: every evaluation an ordinary stored run (issue 23).

``run_search`` runs the nominal runs, then advances every (case, optimiser, seed) search one generation at a time,
all of a generation as one ``run_planned`` batch on one pool of workers kept for the whole search (or the Dask
scheduler). A run already in the store is not run again, so running the same search again, after a kill -9 too,
replays the optimisers against the store and ends at the same evaluations and the same best
(``pipeline.search`` says how the membership holds the search's state).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..config.identity import run_id
from ..config.schemas import RunConfig
from ..store import ResultStore
from .progress import Progress
from .robustness import WORST_SCORE
from .runner import DaskExecutor, LocalExecutor, RunnerError, Summary, run_planned
from .sampling import with_values
from .search import Box, Trace, box, drive, optimiser
from .study import PlannedRun, Study


@dataclass
class SearchResult:
    """What ``run_search`` did: each search's trace, the worst evaluation, and where the time went."""

    study: str
    traces: list[Trace]
    nominal: dict[str, str]  # case -> nominal run id
    ran: int = 0  # runs computed now (the rest were in the store)
    batches: int = 0
    elapsed: float = 0.0  # the whole call [s]
    run_wall: float = 0.0  # inside run_planned [s]
    interrupted: bool = False
    signal: int | None = None
    failed_ids: list[str] = field(default_factory=list)

    @property
    def evaluations(self) -> int:
        return sum(len(t.run_ids) for t in self.traces)

    def worst(self, case: str | None = None) -> tuple[Trace, int] | None:
        """(trace, evaluation) of the lowest score (of ``case``, or of all), the first one on a tie."""
        best = None
        for tr in self.traces:
            if case is not None and tr.case != case or not tr.scores:
                continue
            k = int(np.argmin(tr.scores))
            if best is None or tr.scores[k] < best[0].scores[best[1]]:
                best = (tr, k)
        return best


def nominal_runs(study: Study) -> list[PlannedRun]:
    """The nominal run of each case (replicate 0): the study expanded without the search."""
    return study.expand()


def evaluation(study: Study, nominal: PlannedRun, bx: Box, u: np.ndarray, replicate: int) -> PlannedRun:
    """The stored run of decision ``u`` of a case: its nominal configuration with the box's values set."""
    params = bx.values(u)
    cfg = RunConfig.model_validate(with_values(nominal.config.model_dump(mode="json"), params))
    return PlannedRun(run_id(cfg), study.name, nominal.case, replicate, params, cfg, nominal.spec)


def _scores(store: ResultStore, study: Study, runs: list[PlannedRun]) -> dict[str, float]:
    """run id -> the objective's score, read from the store."""
    col = study.search.objective.column
    df = store.runs()
    df = df[df["run_id"].isin({r.run_id for r in runs})]
    out = {}
    for rid, status, value in zip(df["run_id"], df["status"], df[col] if col in df else [math.nan] * len(df),
                                  strict=True):
        out[rid] = study.search.objective.score({col.removeprefix("metrics."): value}, status)
    return out


def run_search(study: Study, store: ResultStore | str | Path, *, jobs: int = 2, executor: str = "local",
               scheduler: str | None = None, floor: bool = True, simulate_fn: Callable | None = None,
               log: Callable[[str], None] | None = None, quiet: bool = False,
               retry_failed: bool = False) -> SearchResult:
    """Run the search of ``study`` into ``store`` (see the module docstring); return its traces."""
    search = study.search
    if search is None:
        raise ValueError(f"{study.label()} has no search: block")
    store = store if isinstance(store, ResultStore) else ResultStore(store)
    say = log or (lambda text: None)
    start = time.monotonic()
    nominal = {run.case: run for run in nominal_runs(study)}
    boxes = {case: box(search, run.config.model_dump(mode="json")) for case, run in nominal.items()}
    traces = {(case, s): Trace(case, opt, seed, s) for case in nominal for s, (opt, seed) in enumerate(search.slots)}
    gens = {key: optimiser(tr.optimizer, boxes[tr.case].dim, search.budget, search.population, tr.seed)
            for key, tr in traces.items()}
    result = SearchResult(study.name, list(traces.values()), {c: r.run_id for c, r in nominal.items()})
    members: list[PlannedRun] = list(nominal.values())
    if executor not in ("local", "dask") or executor == "dask" and not scheduler:
        raise RunnerError(f"executor {executor!r}: use local, or dask with a scheduler address (--executor dask "
                          "--scheduler tcp://127.0.0.1:8786)")
    pool = LocalExecutor(max(int(jobs), 1)) if executor == "local" else DaskExecutor(scheduler)
    stop = False

    def batch(runs: list[PlannedRun]) -> Summary:
        t0 = time.monotonic()
        summary = run_planned(runs, store, jobs=jobs, executor=pool, floor=floor, simulate_fn=simulate_fn,
                              members=members, progress=Progress(len(runs), quiet=quiet), log=say,
                              retry_failed=retry_failed)
        result.run_wall += time.monotonic() - t0
        result.ran += summary.ok + summary.diverged + summary.failed
        result.failed_ids += [rid for rid in summary.failed_ids if rid not in result.failed_ids]
        result.batches += 1
        if summary.interrupted:
            result.interrupted, result.signal = True, summary.signal
        return summary

    def evaluate(pending: dict[tuple[str, int], np.ndarray]) -> dict[tuple[str, int], np.ndarray]:
        nonlocal stop
        planned: dict[tuple[str, int], list[PlannedRun]] = {}
        for key, rows in pending.items():
            tr = traces[key]
            planned[key] = [evaluation(study, nominal[tr.case], boxes[tr.case], u,
                                       search.replicate(tr.slot, len(tr.run_ids) + i)) for i, u in enumerate(rows)]
            members.extend(planned[key])
        flat = [run for runs in planned.values() for run in runs]
        batch(flat)
        if result.interrupted:
            stop = True
            raise _Stopped
        scores = _scores(store, study, flat)
        out = {}
        for key, runs in planned.items():
            tr = traces[key]
            tr.run_ids += [r.run_id for r in runs]
            tr.scores += [scores.get(r.run_id, math.nan) for r in runs]
            out[key] = np.array(tr.scores[-len(runs):])
        return out

    try:
        batch(list(nominal.values()))
        if not result.interrupted:
            drive(gens, evaluate)
    except _Stopped:
        pass
    finally:
        for gen in gens.values():
            gen.close()
        pool.close(abandon=stop)
    result.elapsed = time.monotonic() - start
    return result


class _Stopped(Exception):
    """A stop signal ended a batch: the search stops; what is stored stays."""


def worst_run(study: Study, store: ResultStore | str | Path) -> PlannedRun:
    """The stored evaluation of the lowest score over every case and optimiser of ``study``'s search (the first on a
    tie, in the order of the membership); RunnerError if the search has no stored evaluation yet."""
    store = store if isinstance(store, ResultStore) else ResultStore(store)
    df = store.index(study=study.name) if store.exists() else None
    if df is None or not len(df) or (df["replicate"] > 0).sum() == 0:
        raise RunnerError(f"{study.label()}: no evaluation of its search is in {store.path}; run it first (tsm run "
                          f"{study.source or 'SPEC'})")
    df = df[df["replicate"] > 0]
    obj = study.search.objective
    col = obj.column.removeprefix("metrics.")
    scores = [obj.score({col: v}, s) for v, s in zip(df.get(obj.column, [math.nan] * len(df)), df["status"],
                                                      strict=True)]
    row = df.iloc[int(np.argmin(scores))]
    cfg = store.config(row["run_id"])
    return PlannedRun(run_id(cfg), study.name, row["case"], int(row["replicate"]), {}, cfg, None)


def describe_search(result: SearchResult, study: Study) -> str:
    """A paragraph on a search call: evaluations, the worst found per case, and the time."""
    search = study.search
    obj = search.objective
    parts = [f"search of {study.name}: {len(result.traces)} searches ({', '.join(search.optimizers)} x "
             f"{len(search.seeds)} seeds x {len(result.nominal)} cases), {result.evaluations} evaluations, "
             f"{result.ran} run now, in {result.batches} batches, {result.elapsed:.1f} s ({result.run_wall:.1f} s in "
             "the runner)"]
    for case in result.nominal:
        found = result.worst(case)
        if found is None:
            continue
        tr, k = found
        value = tr.scores[k] if obj.sense != "max" else -tr.scores[k]
        shown = "-inf (diverged)" if tr.scores[k] <= WORST_SCORE else f"{value:.4g}"
        parts.append(f"{case}: worst {obj.text().split(' = ')[0] if obj.robustness else obj.metric} = {shown} "
                     f"({tr.optimizer}, seed {tr.seed}, evaluation {k + 1}, run {tr.run_ids[k]})")
    return "; ".join(parts)

