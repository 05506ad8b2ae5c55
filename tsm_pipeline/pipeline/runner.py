"""Run planned runs on a pool of worker processes (or a Dask cluster); the parent alone writes the store.

Workers call ``execute_run``: it validates the configuration, simulates, computes metrics,
diagnostics and the A-optimal perfect tracker's torque norms, and returns plain numpy arrays and strings. Anything a run
raises is caught there and returned as a ``failed`` record with the error and traceback, so one
bad run never stops a study. The parent buffers records and commits them to the store in batches
(see ``store.StoreWriter``).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import math
import multiprocessing
import os
import secrets
import signal
import socket
import sys
import threading
import time
import traceback
from collections import deque
from collections.abc import Callable
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..config.identity import canonical_json
from ..config.identity import run_id as compute_id
from ..config.schemas import ComputedBounds, PaperArm, RunConfig
from ..config.series import SERIES
from ..sim.compile import bounds_metrics
from ..sim.contract import floor_key
from ..sim.floor import floor_metrics
from ..sim.serial_floor import has_floor, serial_floor_metrics
from ..sim.simulate import simulate
from ..store import COMPLETE, ResultStore
from ..store.writer import pack
from .lifetime import die_with_parent
from .progress import Progress, duration
from .provenance import git_commit, package_version
from .study import PlannedRun


class RunnerError(RuntimeError):
    """The runner cannot start (missing dependency, unreachable scheduler, ...)."""


# --- the worker side -------------------------------------------------------------------------

_FLOOR_CACHE: dict[str, dict[str, float]] = {}
_COMPILED: set[str] = set()  # the compiled entries this process has called once (compiled or loaded)


@contextlib.contextmanager
def first_compile(name: str):
    """Around this process's first call of the compiled entry ``name`` (a controller's loop, the diagnostics, the
    floor): hold a lock that every process on this machine sharing the numba cache takes for it.

    On a cold cache each worker would compile every loop it meets (tens of seconds each, the same machine code
    twice); with the lock the second one waits for the first, then loads what it wrote. Later calls take no lock.
    """
    if name in _COMPILED:
        yield
        return
    import fcntl

    from .._jit_cache import CACHE_DIR

    CACHE_DIR.mkdir(parents=True, exist_ok=True)
    with open(CACHE_DIR / f"{name}.compiling.lock", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            _COMPILED.add(name)
            fcntl.flock(lock, fcntl.LOCK_UN)


def cached_floor_metrics(cfg: RunConfig) -> dict[str, float]:
    """``floor_metrics`` over the run's ``evaluation.torque_window``, cached per worker on what the floor depends
    on (``floor_key``) and that window."""
    window = cfg.evaluation.torque_window
    key = floor_key(cfg) + repr(window)
    if key not in _FLOOR_CACHE:
        if len(_FLOOR_CACHE) > 256:
            _FLOOR_CACHE.clear()
        of = floor_metrics if isinstance(cfg.robot, PaperArm) else serial_floor_metrics  # closed form, else generic
        _FLOOR_CACHE[key] = {k: float(v) for k, v in of(cfg, window).items()}
    return dict(_FLOOR_CACHE[key])


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%S%z")


def execute_run(run_id: str, config: dict[str, Any], simulate_fn: Callable | None = None,
                floor: bool = True) -> dict[str, Any]:
    """Simulate one run and return its record (plain data); never raises for a bad run.

    Parameters
    ----------
    run_id : the id the parent computed; the worker recomputes it and fails the run on a mismatch
        (a worker with another tsm_pipeline version would otherwise store mislabelled data).
    config : ``RunConfig.model_dump(mode="json")``.
    simulate_fn : replaces ``tsm_pipeline.simulate`` (tests inject failures with it).
    floor : add the A-optimal perfect tracker's metrics (metrics.floor_*) of ``floor.floor_metrics``.

    Returns
    -------
    dict with run_id, config, status ("ok", "diverged" or "failed"), reason, error, traceback,
    arrays {t, q, qd, v, e, e_hat, s, A, v_peak, cum, v_cmd}, diagnostics {name: (N,) array}, metrics
    {name: float}, timings and provenance. ``config.recording`` selects the arrays and diagnostics kept and
    their dtype; the metrics and the status are computed from the full float64 record first.
    """
    t0 = time.perf_counter()
    rec: dict[str, Any] = {
        "run_id": run_id, "config": config, "started": _now(), "host": socket.gethostname(), "pid": os.getpid(),
        "package_version": package_version(), "git_commit": git_commit(), "python": sys.version.split()[0],
        "arrays": {}, "metrics": {}, "diagnostics": {},
    }
    try:
        cfg = RunConfig.model_validate(config)
        if compute_id(cfg) != run_id:
            raise RuntimeError(f"run id mismatch: this worker resolves the configuration to {compute_id(cfg)}, "
                               f"not {run_id}; do the workers run another tsm_pipeline version?")
        rec["canonical"] = canonical_json(cfg)
        with first_compile(f"loop-{cfg.controller.kind}"):
            result = (simulate_fn or simulate)(cfg)
        rec.update(status=result.status, reason=result.reason, t_stop=float(result.t_stop), steps=int(result.steps),
                   sim_wall_time=float(result.wall_time))
        rec["arrays"] = {s.name: np.ascontiguousarray(getattr(result, s.name), dtype=np.float64) for s in SERIES}
        metrics = {key: float(value) for key, value in result.metrics().items()}
        if isinstance(cfg.uncertainty.bounds, ComputedBounds):  # the bounds the law was given, stored with the run
            metrics.update(bounds_metrics(cfg))
        if cfg.recording.diagnostics:
            try:
                with first_compile("diagnostics"):
                    diagnostics = result.diagnostics()
                rec["diagnostics"] = {k: np.ascontiguousarray(v) for k, v in diagnostics.items()}
            except Exception as exc:  # diagnostics are extras: keep the run
                rec["diagnostics_error"] = f"{type(exc).__name__}: {exc}"
        if floor and has_floor(cfg):  # the pose tasks have no perfect tracker yet
            try:
                with first_compile("floor"):
                    extra = cached_floor_metrics(cfg)
            except Exception as exc:  # the floor depends on the config only; keep the run, say why
                rec["floor_error"] = f"{type(exc).__name__}: {exc}"
            else:
                clash = set(extra) & set(metrics)
                if clash:
                    raise RuntimeError(f"torque-floor metric names clash with run metrics: {sorted(clash)}")
                metrics.update(extra)
        rec["metrics"] = metrics
        reason = nonfinite_reason(rec["arrays"], metrics) if rec["status"] == "ok" else None
        if reason:
            rec.update(status="diverged", reason=reason)
        # metrics and status come from the full float64 record above; only now is the record cut to what is stored
        rec["arrays"], rec["diagnostics"] = stored_arrays(cfg, rec["arrays"], rec["diagnostics"])
    except Exception as exc:
        rec.update(status="failed", error=f"{type(exc).__name__}: {exc}", traceback=traceback.format_exc(),
                   arrays={}, metrics={}, diagnostics={})
    rec["run_time"] = time.perf_counter() - t0
    rec["finished"] = _now()
    return rec


def execute_packed(run_id: str, config: dict[str, Any], simulate_fn: Callable | None = None,
                   floor: bool = True) -> dict[str, Any]:
    """``execute_run`` with the record's arrays compressed into the store's blocks (``store.writer.pack``):
    the workers do the compression, so the parent, which writes the store, only copies bytes."""
    return pack(execute_run(run_id, config, simulate_fn, floor))


def stored_arrays(cfg: RunConfig, arrays: dict[str, np.ndarray],
                  diagnostics: dict[str, np.ndarray]) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """The series and diagnostics a run stores under its ``recording`` section: the chosen series (t with any
    of them) and the diagnostics, cast to ``recording.dtype`` except t. ``execute_run`` computes no
    diagnostics when ``recording.diagnostics`` is false, so there are none to drop here."""
    rec = cfg.recording
    dtype = np.dtype(rec.dtype)

    def cast(name: str, arr: np.ndarray) -> np.ndarray:
        return arr if name == "t" or arr.dtype == dtype else arr.astype(dtype)

    kept = {name: cast(name, arrays[name]) for name in rec.stored_series() if name in arrays}
    diag = {name: cast(name, arr) for name, arr in diagnostics.items()}
    return kept, diag


def nonfinite_reason(arrays: dict[str, np.ndarray], metrics: dict[str, Any]) -> str | None:
    """Why a run that ended "ok" is not ok: a non-finite recorded value or an infinite metric; else None.

    A NaN metric computed from finite samples means "undefined" (a window the run does not cover, an
    error that never settles) and is allowed; NaN or inf in the recorded arrays, or an infinite
    metric, means the numbers are broken and the run is recorded as diverged with this reason.
    """
    t = arrays.get("t")
    for name, arr in arrays.items():
        bad = ~np.isfinite(arr)
        if bad.any():
            row = int(np.flatnonzero(bad.reshape(len(arr), -1).any(axis=1))[0])
            when = f" at t = {t[row]:g} s" if t is not None and row < len(t) and np.isfinite(t[row]) else ""
            return f"non-finite values recorded in {name} (first{when}, sample {row} of {len(arr)})"
    for name, value in metrics.items():
        if isinstance(value, float) and math.isinf(value):
            return f"metric {name} is infinite"
    return None


def failed_record(run: PlannedRun, error: str, tb: str | None = None) -> dict[str, Any]:
    """A failed record made by the parent (the worker died or the executor lost the run)."""
    return {"run_id": run.run_id, "config": run.config.model_dump(mode="json"), "status": "failed", "error": error,
            "traceback": tb, "started": _now(), "finished": _now(), "host": socket.gethostname(),
            "package_version": package_version(), "git_commit": git_commit(), "arrays": {}, "metrics": {}}


NO_MAIN_GUARD_EXIT = 86  # exit code of a spawn worker that re-imported a script calling run_planned unguarded


def _worker_init(parent: int) -> None:
    # Ctrl-C reaches the whole process group; the parent decides what happens to running runs.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent(parent)


def _ping() -> int:
    return os.getpid()


def _importing_main() -> bool:
    """True while a spawn worker re-imports the parent's ``__main__`` (multiprocessing's own test)."""
    return bool(getattr(multiprocessing.current_process(), "_inheriting", False))


# --- executors -------------------------------------------------------------------------------


class LocalExecutor:
    """A ProcessPoolExecutor of ``jobs`` workers started with the spawn method."""

    name = "local"

    def __init__(self, jobs: int):
        self.jobs = jobs
        self.slots = jobs
        self._start()

    def _start(self) -> None:
        self._procs: dict[int, Any] = {}
        self.pool = cf.ProcessPoolExecutor(max_workers=self.jobs, mp_context=multiprocessing.get_context("spawn"),
                                           initializer=_worker_init, initargs=(os.getpid(),))

    def ping(self, timeout: float = 300.0) -> None:
        """Wait until a worker has started; RunnerError if the workers die as they start."""
        fut = self.pool.submit(_ping)  # not self.submit: that one is for runs
        self._procs.update(getattr(self.pool, "_processes", None) or {})
        try:
            fut.result(timeout=timeout)
        except BrokenProcessPool:
            codes = self._exit_codes(timeout=10.0)  # the dead worker's code, even when a loaded machine reaps it late
            self.close(abandon=True)
            codes += self._exit_codes()  # and once the pool is shut down (CI saw the code 86 only then)
            if NO_MAIN_GUARD_EXIT in codes:
                raise RunnerError(
                    "run_planned was called while a worker process imported your script: the spawned workers "
                    "re-import the main module, so a script that runs studies must put that code under "
                    "`if __name__ == \"__main__\":` (the standard multiprocessing main guard). Nothing was run "
                    "or stored.") from None
            raise RunnerError(f"the worker processes die as they start ({self.death() or 'no exit code'}); "
                              "nothing was run or stored. Does `python -c 'import tsm_pipeline'` work?") from None
        except cf.TimeoutError:
            self.close(abandon=True)
            raise RunnerError(f"no worker process started within {timeout:g} s; nothing was run") from None
        except BaseException:  # Ctrl-C or a stop signal while the workers start
            self.close(abandon=True)
            raise

    def submit(self, fn, *args):
        fut = self.pool.submit(fn, *args)
        self._procs.update(getattr(self.pool, "_processes", None) or {})  # to read exit codes after a crash
        return fut

    def wait(self, futures, timeout: float):
        done, _ = cf.wait(list(futures), timeout=timeout, return_when=cf.FIRST_COMPLETED)
        return done

    def _exit_codes(self, timeout: float = 0.5) -> list[int | None]:
        codes = []
        for proc in list(self._procs.values()):
            with contextlib.suppress(Exception):
                proc.join(timeout=timeout)
            codes.append(proc.exitcode)
        return codes

    def death(self) -> str:
        """How the pool's dead workers ended ('killed by SIGKILL', 'exit code 3'), or ''."""
        causes = []
        for code in self._exit_codes():
            if code is None or code == 0:
                continue
            if code < 0:
                name = signal.Signals(-code).name if -code in signal.valid_signals() else f"signal {-code}"
                hint = ": out of memory, or killed from outside" if -code == signal.SIGKILL else ""
                causes.append(f"killed by {name}{hint}")
            else:
                causes.append(f"exit code {code}")
        return "; ".join(dict.fromkeys(causes))

    def restart(self) -> None:
        self.close(abandon=True)
        self._start()

    def close(self, abandon: bool = False) -> None:
        if abandon:
            for proc in list(getattr(self.pool, "_processes", {}).values()):  # no public terminate before 3.14
                proc.terminate()
        self.pool.shutdown(wait=True, cancel_futures=True)


class DaskExecutor:
    """Runs on an existing Dask distributed cluster (``distributed.Client(address)``)."""

    name = "dask"

    def __init__(self, address: str):
        try:
            from distributed import Client
        except ImportError:
            raise RunnerError("--executor dask needs the 'distributed' package "
                              "(pip install tsm-pipeline[dask])") from None
        try:
            self.client = Client(address, timeout="15s", set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise RunnerError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
        threads = sum(self.client.nthreads().values())
        self.slots = max(2 * threads, 2)
        self.futures: list = []

    def submit(self, fn, *args):
        fut = self.client.submit(fn, *args, pure=False, key=f"tsm-run-{args[0]}-{secrets.token_hex(4)}")
        self.futures = [f for f in self.futures if not f.done()] + [fut]
        return fut

    def wait(self, futures, timeout: float):
        # distributed.wait needs a default client; polling keeps this client private
        deadline = time.monotonic() + timeout
        while True:
            done = {fut for fut in futures if fut.done()}
            if done or time.monotonic() >= deadline:
                return done
            time.sleep(0.02)

    def restart(self) -> None:
        pass

    def ping(self) -> None:
        pass

    def death(self) -> str:
        return ""

    def close(self, abandon: bool = False) -> None:
        pending = [fut for fut in self.futures if not fut.done()]
        if pending:  # abandoned (Ctrl-C twice, or an error): do not leave work on the cluster
            with contextlib.suppress(Exception):
                self.client.cancel(pending)
        self.client.close()


# --- the parent loop -------------------------------------------------------------------------


@dataclass
class Summary:
    """What a call of ``run_planned`` did."""

    store: Path
    planned: int = 0  # study memberships
    unique: int = 0  # distinct run ids
    skipped: int = 0  # already complete in the store
    skipped_failed: int = 0  # failed before and not retried
    to_run: int = 0
    ok: int = 0
    diverged: int = 0
    failed: int = 0
    not_run: int = 0
    interrupted: bool = False
    signal: int | None = None  # the signal that stopped the call (SIGINT, SIGTERM, SIGHUP), if any
    elapsed: float = 0.0
    failed_ids: list[str] = field(default_factory=list)

    @property
    def any_failed(self) -> bool:
        return bool(self.failed_ids)


def plan_statuses(runs: list[PlannedRun], statuses: dict[str, str], force: bool = False,
                  retry_failed: bool = False) -> dict[str, str]:
    """run_id -> 'new' | 'rerun' | 'retry' | 'done' | 'failed' (failed, not retried) for each distinct run."""
    out = {}
    for run in runs:
        if run.run_id in out:
            continue
        status = statuses.get(run.run_id)
        if status is None:
            out[run.run_id] = "new"
        elif force:
            out[run.run_id] = "rerun"
        elif status == "failed":
            out[run.run_id] = "retry" if retry_failed else "failed"
        else:
            out[run.run_id] = "done"
    return out


def _cost(run: PlannedRun) -> float:
    sim = run.config.simulation
    return sim.t_final / sim.dt


def _first_of_each_law(todo: list[PlannedRun]) -> list[PlannedRun]:
    """``todo`` with the first run of each controller kind moved to the front: on a cold cache the workers then
    compile different loops at once (``first_compile`` keeps them from compiling the same one twice)."""
    firsts: dict[str, int] = {}
    for i, run in enumerate(todo):
        firsts.setdefault(run.config.controller.kind, i)
    lead = set(firsts.values())
    return [todo[i] for i in sorted(lead)] + [run for i, run in enumerate(todo) if i not in lead]


def run_planned(runs: list[PlannedRun], store: ResultStore | str | Path, *, jobs: int = 2,
                executor: str | LocalExecutor | DaskExecutor = "local",
                scheduler: str | None = None, force: bool = False, retry_failed: bool = False,
                wait: bool | float = False, floor: bool = True, simulate_fn: Callable | None = None,
                progress: Progress | None = None, log: Callable[[str], None] | None = None,
                commit_every: float = 5.0, members: list[PlannedRun] | None = None) -> Summary:
    """Run every planned run that is not complete in ``store`` and commit the results.

    Parameters
    ----------
    runs : from ``Study.expand()`` (several studies may share runs; each distinct id runs once).
    members : the studies' members to record, if not ``runs`` (``tsm run --sample K`` computes one sample of a
        study and keeps the study's whole membership; a member whose run is not stored is not in the index).
    store : the result store; its writer lock is held for the whole call.
    jobs : worker processes of the local executor.
    executor, scheduler : "local", or "dask" with the scheduler address; or an executor already started
        (``LocalExecutor``, ``DaskExecutor``), which the call uses and leaves open (a search's batches share one).
    force : re-run complete runs too; retry_failed : re-run failed ones.
    wait : wait for another writer's lock (True, or seconds) instead of failing at once.
    floor : add torque-floor metrics (RunnerError if ``torque_floor.floor_metrics`` is missing).
    simulate_fn : replaces ``simulate`` in the workers (must be importable by them).

    The first Ctrl-C (SIGINT) commits the finished runs and stops dispatching; the running runs finish
    and are stored (a second Ctrl-C abandons them). SIGTERM and SIGHUP commit the finished runs and stop
    the workers at once. ``Summary.signal`` says which signal stopped the call. Completed runs are
    never lost. Called from a spawn worker's import of an unguarded script, it exits that worker, and
    the parent's call raises RunnerError naming the ``if __name__ == "__main__":`` guard.
    """
    if _importing_main():  # a spawn worker re-imports the script that called us: it must not run studies
        raise SystemExit(NO_MAIN_GUARD_EXIT)
    store = store if isinstance(store, ResultStore) else ResultStore(store)
    say = log or (lambda text: print(text, file=sys.stderr, flush=True))
    summary = Summary(store=store.path, planned=len(runs))
    by_id: dict[str, PlannedRun] = {}
    for run in runs:
        by_id.setdefault(run.run_id, run)
    summary.unique = len(by_id)
    studies: dict[str, list[tuple[str, str, int]]] = {}
    for run in runs if members is None else members:
        studies.setdefault(run.study, []).append((run.run_id, run.case, run.replicate))

    start = time.monotonic()
    with store.writer(wait=wait, on_wait=lambda who: say(f"waiting for the store lock held by {who} ..."),
                      max_age=commit_every) as writer:
        statuses = {rid: writer.status(rid) for rid in by_id}
        plan = plan_statuses(runs, {k: v for k, v in statuses.items() if v is not None}, force, retry_failed)
        pending = [by_id[rid] for rid, what in plan.items() if what in ("new", "rerun", "retry")]
        todo = _first_of_each_law(sorted(pending, key=_cost, reverse=True))  # longest first: busy to the end
        summary.skipped = sum(what == "done" for what in plan.values())
        summary.skipped_failed = sum(what == "failed" for what in plan.values())
        summary.failed_ids = [rid for rid, what in plan.items() if what == "failed"]
        summary.to_run = len(todo)
        # workers first: if they cannot start (an unguarded script), the store stays as it was
        loop = _Loop(todo, writer, summary, jobs, executor, scheduler, floor, simulate_fn) if todo else None
        try:
            for study, rows in studies.items():
                writer.set_study_members(study, rows)
            for study, spec in {run.study: run.spec for run in runs if run.spec is not None}.items():
                writer.set_study_spec(study, spec)  # the report reads the study's description and report: block
        except BaseException:  # a stop signal (the CLI turns SIGTERM into an exception) before the loop
            if loop is not None:
                loop.executor.close(abandon=True)
            raise
        if loop is None:
            writer.commit()
            summary.elapsed = time.monotonic() - start
            return summary
        progress = progress or Progress(len(todo))
        loop.run(progress)
        progress.close()
    summary.elapsed = time.monotonic() - start
    return summary


_STOP_SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name))


class _Loop:
    """Dispatch, collect, commit; handles stop signals and dead workers."""

    def __init__(self, todo, writer, summary, jobs, executor, scheduler, floor, simulate_fn):
        self.queue = deque(todo)
        self.writer, self.summary = writer, summary
        self.floor, self.simulate_fn = floor, simulate_fn
        self.signals: list[int] = []  # stop signals received, in order (the handler only records them)
        self.told = 0  # how many of them the loop has acted on
        self.suspects: deque[PlannedRun] = deque()  # in flight when a worker died: re-run alone
        self.alone: str | None = None  # the run id now running alone, if any
        self.death = ""  # how the workers of the last broken pool ended
        self.owned = isinstance(executor, str)  # a started executor given by the caller stays open for its next call
        if not self.owned:
            self.executor = executor
        elif executor == "local":
            self.executor = LocalExecutor(max(int(jobs), 1))
        elif executor == "dask":
            if not scheduler:
                raise RunnerError("--executor dask needs --scheduler ADDRESS (e.g. tcp://127.0.0.1:8786)")
            self.executor = DaskExecutor(scheduler)
        else:
            raise RunnerError(f"unknown executor {executor!r}; use local or dask")
        self.executor.ping()

    @property
    def stopping(self) -> bool:
        return bool(self.signals)

    @property
    def abandon(self) -> bool:
        """Stop the running runs too: a second signal, or any SIGTERM / SIGHUP."""
        return len(self.signals) >= 2 or any(sig != signal.SIGINT for sig in self.signals)

    def _on_signal(self, signum, frame) -> None:
        self.signals.append(signum)  # nothing else here: the loop acts on it between two waits

    def _act_on_signals(self, progress: Progress) -> None:
        """Say what a new stop signal does, and commit the finished runs at once."""
        if self.told == len(self.signals):
            return
        self.told = len(self.signals)
        name = signal.Signals(self.signals[-1]).name
        if self.abandon:
            progress.message(f"{name}: committing the finished runs and stopping the workers")
        else:
            progress.message(f"{name}: no new runs will start; the finished runs are committed; waiting for the "
                             "running ones to finish (Ctrl-C again to abandon them)")
        self.writer.commit()

    def run(self, progress: Progress) -> None:
        main = threading.current_thread() is threading.main_thread()
        previous = {sig: signal.signal(sig, self._on_signal) for sig in _STOP_SIGNALS} if main else {}
        inflight: dict[Any, PlannedRun] = {}
        try:
            while self.queue or self.suspects or inflight:
                self._act_on_signals(progress)
                if self.abandon:
                    break
                if self.suspects and not inflight and not self.stopping:
                    run = self.suspects.popleft()
                    self.alone = run.run_id
                    if not self._dispatch(run, inflight, self.suspects, progress):
                        self.alone = None
                        continue
                broke = False
                while (self.queue and not self.suspects and self.alone is None and not self.stopping
                       and len(inflight) < self.executor.slots):
                    if not self._dispatch(self.queue.popleft(), inflight, self.queue, progress):
                        broke = True
                        break
                if broke:
                    continue
                if not inflight:
                    break
                done = self.executor.wait(inflight, timeout=0.25)
                broken: list[PlannedRun] = []
                for fut in done:
                    run = inflight.pop(fut)
                    try:
                        record = fut.result()
                    except BrokenProcessPool:
                        broken.append(run)
                        continue
                    except Exception as exc:  # the executor lost the run (e.g. dask KilledWorker)
                        record = failed_record(run, f"{type(exc).__name__}: {exc}", traceback.format_exc())
                    if run.run_id == self.alone:
                        self.alone = None
                    self._finish(run, record, progress)
                if broken:
                    broken += inflight.values()
                    inflight.clear()
                    self._broken(broken, progress)
                self.writer.maybe_commit()
                progress.draw()
            self._act_on_signals(progress)
        except BaseException:
            self.executor.close(abandon=True)
            raise
        else:
            if self.owned or self.abandon:
                self.executor.close(abandon=self.abandon)
            self.writer.commit()  # the last batch, while a signal still only sets a flag
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
            self.summary.not_run = len(self.queue) + len(self.suspects) + len(inflight)
            self.summary.interrupted = self.stopping
            self.summary.signal = self.signals[0] if self.signals else None

    def _broken(self, runs: list[PlannedRun], progress: Progress) -> None:
        """The pool broke with ``runs`` in flight: re-run them alone on a new pool, unless stopping."""
        if self.stopping:  # e.g. SIGTERM to the whole process group killed the workers too: not their fault
            self.queue.extendleft(runs)
            return
        self.death = self.executor.death()
        for run in runs:
            self._lost(run, progress)
        self.executor.restart()

    def _submit(self, run: PlannedRun):
        return self.executor.submit(execute_packed, run.run_id, run.config.model_dump(mode="json"),
                                    self.simulate_fn, self.floor)

    def _dispatch(self, run: PlannedRun, inflight: dict[Any, PlannedRun], origin: deque, progress: Progress) -> bool:
        """Submit ``run``, or return False if a worker died since the last wait and broke the pool first:
        the runs in flight are then handled as lost, and ``run``, which never started, goes back to ``origin``."""
        try:
            inflight[self._submit(run)] = run
            return True
        except BrokenProcessPool:
            origin.appendleft(run)
            lost = list(inflight.values())
            inflight.clear()
            self._broken(lost, progress)
            return False

    def _lost(self, run: PlannedRun, progress: Progress) -> None:
        """A worker died with this run in flight. Which run killed it is unknown, so each run in flight
        is re-run alone; a run that kills its worker while running alone is recorded as failed."""
        if run.run_id != self.alone:
            self.suspects.append(run)
            return
        self.alone = None
        how = f"; the worker ended: {self.death}" if self.death else ""  # best effort: exit codes may be gone
        self._finish(run, failed_record(run, "the worker process died while running this run alone: "
                                              f"it crashed or was killed (out of memory?){how}"), progress)

    def _finish(self, run: PlannedRun, record: dict[str, Any], progress: Progress) -> None:
        self.writer.add(record)
        status = record["status"]
        if status == "failed":
            self.summary.failed += 1
            self.summary.failed_ids.append(run.run_id)
        elif status == "diverged":
            self.summary.diverged += 1
        else:
            self.summary.ok += 1
        label = f"{run.run_id} {run.study}/{run.case}"
        progress.update(status, label, float(record.get("run_time") or 0.0), record.get("error"))
        for key in ("floor_error", "diagnostics_error"):
            if record.get(key):
                progress.message(f"warning: {label}: {key.replace('_', ' ')}: {record[key]}")


def describe(summary: Summary) -> str:
    """A one-paragraph account of a ``run_planned`` call."""
    ran = summary.ok + summary.diverged + summary.failed
    parts = [f"{summary.unique} distinct runs ({summary.planned} in the studies)"]
    parts.append(f"{summary.skipped} already complete")
    if ran:
        parts.append(f"{ran} run now: {summary.ok} ok, {summary.diverged} diverged, {summary.failed} failed")
    if summary.skipped_failed:
        parts.append(f"{summary.skipped_failed} failed earlier and were not retried")
    if summary.not_run:
        parts.append(f"{summary.not_run} not run")
    return "; ".join(parts) + f"; {duration(summary.elapsed)}. Store: {summary.store}"


__all__ = ["execute_run", "run_planned", "Summary", "RunnerError", "plan_statuses", "describe", "COMPLETE"]
