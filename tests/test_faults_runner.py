"""Faults around the runner: dying and out-of-memory workers, diverging runs, two writers, a reader
building the report while `tsm run` writes."""

from __future__ import annotations

import concurrent.futures as cf
import os
import resource
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from tsm_pipeline import ResultStore, Study, simulate
from tsm_pipeline.config.schemas import RunConfig
from tsm_pipeline.pipeline.runner import LocalExecutor, run_planned

TSM = str(Path(sys.executable).with_name("tsm"))
SHORT = {"simulation": {"t_final": 0.05}, "evaluation": {"torque_window": [0, 0.05], "error_window": [0, 0.05]}}


def quiet(_text):
    pass


def exiting_simulate(cfg: RunConfig):
    """The baseline's worker exits at once (os._exit), as a crashing extension would."""
    if cfg.controller.kind == "zergeroglu":
        os._exit(3)
    return simulate(cfg)


def oom_simulate(cfg: RunConfig):
    """The baseline allocates until its worker's address space (RLIMIT_AS, 1 GiB) is exhausted."""
    if cfg.controller.kind == "zergeroglu":
        resource.setrlimit(resource.RLIMIT_AS, (1 << 30, resource.RLIM_INFINITY))
        hog = []
        while True:
            hog.append(np.ones(1 << 24))  # 128 MiB at a time
    return simulate(cfg)


def sleepy_simulate(cfg: RunConfig):
    """The baseline writes its pid to $TSM_TEST_PIDFILE and sleeps until killed from outside."""
    if cfg.controller.kind == "zergeroglu":
        Path(os.environ["TSM_TEST_PIDFILE"]).write_text(str(os.getpid()))
        time.sleep(120)
    return simulate(cfg)


def small_study(name="small") -> Study:
    return Study(name=name, base=SHORT, grid={"simulation.seed": [1, 2]},
                 cases={"tsm": {"controller": {"kind": "tsm", "switching": "boundary_layer"}},
                        "zerg": {"controller": {"kind": "zergeroglu"}}})


@pytest.mark.slow
def test_a_worker_that_exits_is_a_failed_run_and_the_rest_completes(tmp_path):
    store = ResultStore(tmp_path / "r.h5")
    summary = run_planned(small_study().expand(), store, jobs=2, simulate_fn=exiting_simulate, floor=False, log=quiet)
    assert (summary.ok, summary.failed) == (2, 2)
    idx = store.index()
    failed = idx[idx.status == "failed"]
    assert set(failed.case) == {"zerg"} and set(idx[idx.status == "ok"].case) == {"tsm"}
    assert all("worker process died while running this run alone" in e for e in failed.error), failed.error.tolist()


@pytest.mark.slow
def test_a_pool_broken_before_the_next_submit_is_handled_like_one_broken_in_flight(tmp_path, monkeypatch):
    """The race CI once hit: a worker exits between two dispatches, so submit() itself raises
    BrokenProcessPool. Forced here: every submit first waits until the runs already submitted are done."""
    real_submit = LocalExecutor.submit
    submitted = []

    def late_submit(self, fn, *args):
        cf.wait(submitted, timeout=60)
        fut = real_submit(self, fn, *args)
        submitted.append(fut)
        return fut

    monkeypatch.setattr(LocalExecutor, "submit", late_submit)
    store = ResultStore(tmp_path / "r.h5")
    summary = run_planned(small_study().expand(), store, jobs=2, simulate_fn=exiting_simulate, floor=False, log=quiet)
    assert (summary.ok, summary.failed, summary.not_run) == (2, 2, 0)
    idx = store.index()
    assert set(idx[idx.status == "failed"].case) == {"zerg"} and set(idx[idx.status == "ok"].case) == {"tsm"}


def test_out_of_memory_in_a_worker_is_a_failed_run_with_the_reason(tmp_path):
    store = ResultStore(tmp_path / "r.h5")
    summary = run_planned(small_study().expand(), store, jobs=2, simulate_fn=oom_simulate, floor=False, log=quiet)
    assert (summary.ok, summary.failed) == (2, 2)
    idx = store.index()
    failed = idx[idx.status == "failed"]
    assert set(failed.case) == {"zerg"}
    assert all(e.startswith("MemoryError") for e in failed.error), failed.error.tolist()
    assert "oom_simulate" in store.record(failed.run_id.iloc[0])["traceback"]


@pytest.mark.slow
def test_a_worker_killed_from_outside_is_a_failed_run(tmp_path, monkeypatch):
    pidfile = tmp_path / "pid"
    monkeypatch.setenv("TSM_TEST_PIDFILE", str(pidfile))
    study = Study(name="one", base=SHORT, cases={"zerg": {"controller": {"kind": "zergeroglu"}}, "tsm": {}})

    def killer():
        for _ in range(3):  # first in the pool, then alone on a fresh pool
            deadline = time.monotonic() + 60
            while not pidfile.exists() and time.monotonic() < deadline:
                time.sleep(0.02)
            try:
                pid = int(pidfile.read_text())
                pidfile.unlink()
                os.kill(pid, 9)
            except (OSError, ValueError):  # the run is already recorded: nothing left to kill
                return

    thread = threading.Thread(target=killer, daemon=True)
    thread.start()
    store = ResultStore(tmp_path / "r.h5")
    summary = run_planned(study.expand(), store, jobs=2, simulate_fn=sleepy_simulate, floor=False, log=quiet)
    assert (summary.ok, summary.failed) == (1, 1)
    err = store.index().set_index("case").loc["zerg", "error"]
    assert "worker process died while running this run alone" in err


def test_diverging_runs_are_recorded_as_diverged_with_the_time(tmp_path):
    study = Study(name="div", base=SHORT, cases={
        "printed-r": {"controller": {"kind": "zergeroglu", "r_sign": "as_printed"}},
        "speed-cap": {"simulation": {"max_joint_speed": 0.01}},
        "fine": {}})
    store = ResultStore(tmp_path / "r.h5")
    summary = run_planned(study.expand(), store, jobs=2, floor=False, log=quiet)
    assert (summary.ok, summary.diverged, summary.failed) == (1, 2, 0) and not summary.any_failed
    idx = store.index().set_index("case")
    assert idx.loc["printed-r", "status"] == "diverged" and idx.loc["printed-r", "t_stop"] == pytest.approx(1.29e-3)
    assert idx.loc["speed-cap", "status"] == "diverged" and idx.loc["speed-cap", "t_stop"] < 0.05
    assert all("max_joint_speed" in idx.loc[c, "reason"] for c in ("printed-r", "speed-cap"))
    ts = store.timeseries(idx.loc["printed-r", "run_id"])  # the data up to the stop is kept
    assert ts.index[-1] <= 1.29e-3 + 1e-12 and np.isfinite(ts.to_numpy()).all()


SPEC = """\
name: {name}
base: {{simulation: {{t_final: 1.0}}, evaluation: {{torque_window: [0, 0.5], error_window: [0, 0.5]}}}}
grid: {{controller.epsilon: [0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.1, 0.11, 0.12]}}
"""


def write_spec(folder: Path, name: str) -> Path:
    path = folder / f"{name}.yaml"
    path.write_text(SPEC.format(name=name))
    return path


def tsm_run(*args) -> subprocess.Popen:
    return subprocess.Popen([TSM, "run", *map(str, args), "--jobs", "2", "--commit-every", "0.2"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def comparable(store: ResultStore):
    idx = store.index()
    cols = [c for c in idx.columns if c.startswith("metrics.") or c in ("run_id", "study", "case", "status")]
    return idx[cols]


@pytest.mark.slow
def test_two_tsm_runs_on_one_store_never_interleave(tmp_path):
    a, b = write_spec(tmp_path, "a"), write_spec(tmp_path, "b")
    # the first run must still hold the lock when the queued one starts (after the second's start-up): 1 s runs
    # let it finish first on a fresh clone
    a.write_text(a.read_text().replace("t_final: 1.0", "t_final: 3.0"))
    b.write_text(b.read_text().replace("t_final: 1.0", "t_final: 0.5"))
    serial = tmp_path / "serial.h5"
    for spec in (a, b):
        proc = tsm_run(spec, "--store", serial)
        assert proc.wait(timeout=120) == 0
    store = tmp_path / "r.h5"
    first = tsm_run(a, "--store", store)
    lock = Path(str(store) + ".lock")
    deadline = time.monotonic() + 60
    while not (lock.exists() and lock.read_text()) and time.monotonic() < deadline:
        time.sleep(0.02)
    second = tsm_run(a, "--store", store)  # stops at once
    err = second.communicate(timeout=60)[1]
    print(f"\n[second tsm run] {err.strip()}")
    assert second.returncode == 2 and "is being written by another tsm run (pid" in err and "--wait" in err
    queued = tsm_run(b, "--store", store, "--wait")  # waits for the lock, then runs
    assert first.wait(timeout=120) == 0
    out = queued.communicate(timeout=120)[1]
    assert queued.returncode == 0 and "waiting for the store lock" in out
    got, ref = comparable(ResultStore(store)), comparable(ResultStore(serial))
    assert got.equals(ref)


@pytest.mark.slow
def test_the_report_built_while_tsm_run_writes_sees_only_complete_runs(tmp_path):
    from tsm_pipeline.report import build_report
    from tsm_pipeline.report.data import StoreSource

    spec = write_spec(tmp_path, "live")
    store = ResultStore(tmp_path / "r.h5")

    class Checking(StoreSource):
        """Every run listed in an index read has its whole time series."""

        seen: list[int] = []

        def index(self):
            idx = super().index()
            for rid, t_stop in zip(idx.run_id, idx.t_stop, strict=True):
                ts = self._store.timeseries(rid)
                assert len(ts) == 1001 and ts.index[-1] == pytest.approx(t_stop)
            self.seen.append(len(idx))
            return idx

    writer = tsm_run(spec, "--store", store.path)
    deadline = time.monotonic() + 120
    while not store.exists():  # a writer that stops before its first commit fails the test, not hangs it
        assert writer.poll() is None and time.monotonic() < deadline, writer.communicate()[1]
        time.sleep(0.02)
    reports = 0
    while writer.poll() is None and reports < 3:
        build_report(store.path, tmp_path / f"rep{reports}", source=Checking(store))
        reports += 1
    assert writer.wait(timeout=120) == 0
    build_report(store.path, tmp_path / "final", source=Checking(store))
    assert Checking.seen[-1] == 12 and reports >= 1
