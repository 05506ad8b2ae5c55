"""The runner: workers return records, failures are recorded, resumption, Dask equivalence, Ctrl-C."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tsm_pipeline import ResultStore, Study, simulate
from tsm_pipeline.config.identity import run_id
from tsm_pipeline.config.schemas import RunConfig
from tsm_pipeline.pipeline.runner import RunnerError, execute_run, nonfinite_reason, run_planned

SHORT = {"simulation": {"t_final": 0.05}, "evaluation": {"torque_window": [0, 0.05], "error_window": [0, 0.05]}}


def exploding_simulate(cfg: RunConfig):
    """simulate(), except that the baseline raises (a stand-in for bad numerics in a worker)."""
    if cfg.controller.kind == "zergeroglu":
        raise FloatingPointError("deliberate failure of the baseline")
    return simulate(cfg)


def dying_simulate(cfg: RunConfig):
    """simulate(), except that the baseline kills its worker process."""
    if cfg.controller.kind == "zergeroglu":
        os.kill(os.getpid(), signal.SIGKILL)
    return simulate(cfg)


def small_study(**kw) -> Study:
    return Study(name=kw.pop("name", "small"), base=SHORT, grid={"simulation.seed": [1, 2]},
                 cases={"eq3.13-3.23": {"controller": {"kind": "tsm", "switching": "boundary_layer"}},
                        "eq4.5": {"controller": {"kind": "zergeroglu"}}}, **kw)


def quiet(_text):
    pass


def test_execute_run_returns_arrays_metrics_and_provenance():
    cfg = RunConfig.model_validate(SHORT)
    rec = execute_run(run_id(cfg), cfg.model_dump(mode="json"))
    assert rec["status"] == "ok" and rec["run_id"] == run_id(cfg)
    assert rec["arrays"]["q"].shape == (51, 3) and rec["arrays"]["t"][-1] == pytest.approx(0.05)
    assert "torque_norm_l2" in rec["metrics"] and "floor_peak_torque" in rec["metrics"]
    assert rec["diagnostics"] and all(v.shape[0] == 51 for v in rec["diagnostics"].values())
    assert rec["host"] and rec["package_version"] and rec["canonical"].startswith("{")


def test_execute_run_records_an_exception_as_failed():
    cfg = RunConfig.model_validate({**SHORT, "controller": {"kind": "zergeroglu"}})
    rec = execute_run(run_id(cfg), cfg.model_dump(mode="json"), exploding_simulate)
    assert rec["status"] == "failed" and rec["error"].startswith("FloatingPointError: deliberate")
    assert "exploding_simulate" in rec["traceback"] and rec["arrays"] == {}


def test_execute_run_rejects_an_id_it_does_not_compute():
    cfg = RunConfig.model_validate(SHORT)
    rec = execute_run("0" * 16, cfg.model_dump(mode="json"))
    assert rec["status"] == "failed" and "run id mismatch" in rec["error"]


def test_small_study_on_two_workers_end_to_end(tmp_path):
    study = small_study()
    runs = study.expand()
    store = ResultStore(tmp_path / "results.h5")
    summary = run_planned(runs, store, jobs=2, simulate_fn=exploding_simulate, log=quiet)
    assert (summary.ok, summary.failed, summary.to_run) == (2, 2, 4)
    idx = store.index()
    assert list(idx.run_id) == [r.run_id for r in runs]  # the study's order
    assert list(idx.case) == [r.case for r in runs]
    assert idx.set_index("run_id")["simulation.seed"].to_dict() == {r.run_id: r.config.simulation.seed for r in runs}
    status = idx.set_index("case").status
    assert set(status["eq3.13-3.23"]) == {"ok"} and set(status["eq4.5"]) == {"failed"}
    failed = idx[idx.status == "failed"].run_id.iloc[0]
    assert "deliberate failure" in store.record(failed)["traceback"]
    # stored data equal a simulation in this process
    ok = [r for r in runs if r.case == "eq3.13-3.23"][0]
    np.testing.assert_array_equal(store.timeseries(ok.run_id)[["q1", "q2", "q3"]].to_numpy(),
                                  simulate(ok.config).q)
    # a second run computes nothing and leaves the file alone; failed runs still count as failed
    stamp = os.stat(store.path).st_mtime_ns
    again = run_planned(runs, store, jobs=2, simulate_fn=exploding_simulate, log=quiet)
    assert again.to_run == 0 and again.skipped == 2 and again.skipped_failed == 2 and again.any_failed
    assert os.stat(store.path).st_mtime_ns == stamp
    # --retry-failed runs the failed ones only
    retried = run_planned(runs, store, jobs=2, retry_failed=True, log=quiet)
    assert retried.to_run == 2 and retried.ok == 2 and not retried.any_failed
    assert set(store.index().status) == {"ok"}


@pytest.mark.slow
def test_runs_in_flight_when_a_worker_dies_are_rerun_alone_and_only_the_killer_fails(tmp_path):
    runs = small_study().expand()
    store = ResultStore(tmp_path / "results.h5")
    summary = run_planned(runs, store, jobs=2, simulate_fn=dying_simulate, log=quiet)
    assert summary.ok == 2 and summary.failed == 2
    idx = store.index()
    assert set(idx[idx.status == "failed"].case) == {"eq4.5"}
    assert all("worker process died while running this run alone" in e for e in idx[idx.status == "failed"].error)


@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_ids_and_results(tmp_path):
    distributed = pytest.importorskip("distributed")
    runs = small_study().expand()
    local, remote = ResultStore(tmp_path / "local.h5"), ResultStore(tmp_path / "dask.h5")
    run_planned(runs, local, jobs=2, log=quiet)
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        summary = run_planned(runs, remote, executor="dask", scheduler=cluster.scheduler_address, log=quiet)
    assert summary.ok == 4
    a, b = local.index(), remote.index()
    assert list(a.run_id) == list(b.run_id)
    metrics = [c for c in a.columns if c.startswith("metrics.")]
    assert np.array_equal(a[metrics].to_numpy(float), b[metrics].to_numpy(float), equal_nan=True)
    for rid in a.run_id:
        assert local.timeseries(rid).equals(remote.timeseries(rid))
        assert local.config(rid) == remote.config(rid)


def test_dask_without_scheduler_is_an_error(tmp_path):
    with pytest.raises(RunnerError, match="needs --scheduler"):
        run_planned(small_study().expand(), tmp_path / "r.h5", executor="dask", log=quiet)


@pytest.mark.slow
def test_ctrl_c_stops_dispatch_keeps_completed_runs_and_says_how_to_resume(tmp_path):
    spec = tmp_path / "slow.yaml"
    spec.write_text("name: slow\nbase: {simulation: {t_final: 0.6}, "
                    "evaluation: {torque_window: [0, 0.6], error_window: [0, 0.6]}}\n"
                    "grid: {controller.epsilon: [0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08]}\n")
    store = tmp_path / "r.h5"
    cmd = [str(Path(sys.executable).with_name("tsm")), "run", str(spec), "--store", str(store), "--jobs", "1",
           "--no-floor"]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True, start_new_session=True)
    lines = []
    for line in proc.stderr:
        lines.append(line)
        if " ok " in line:
            break
    os.killpg(proc.pid, signal.SIGINT)  # as a terminal does: the whole process group
    rest = proc.stderr.read()
    proc.wait(timeout=60)
    assert proc.returncode == 130, "".join(lines) + rest
    assert "to resume, run the same command again" in rest
    done = len(ResultStore(store).index())
    assert 1 <= done < 8
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert again.returncode == 0, again.stderr
    assert f"{done} already complete" in again.stderr
    assert len(ResultStore(store).index()) == 8


def test_the_longest_runs_are_dispatched_first(tmp_path, monkeypatch):
    import tsm_pipeline.pipeline.runner as runner

    order = []

    class Recorder(runner.LocalExecutor):
        def submit(self, fn, *args):
            order.append(args[1]["simulation"]["dt"])
            return super().submit(fn, *args)

    monkeypatch.setattr(runner, "LocalExecutor", Recorder)
    study = Study(name="dt", base=SHORT, zip=[{"simulation.dt": [1e-4, 1e-5, 5e-5],
                                              "simulation.control_period": [1e-4, 1e-5, 5e-5]}])
    run_planned(study.expand(), tmp_path / "r.h5", jobs=1, floor=False, log=quiet)
    assert order == [1e-5, 5e-5, 1e-4]


# --- non-finite results are never ok -------------------------------------------------------------


def nan_error_simulate(cfg: RunConfig):
    """simulate(), with the recorded task error NaN from t = 0.02 s on (what a NaN target used to give)."""
    result = simulate(cfg)
    e = result.e.copy()
    e[result.t >= 0.02 - 1e-12] = np.nan
    return result.replace(e=e)


def test_a_run_with_non_finite_recorded_errors_is_not_ok_and_says_where():
    cfg = RunConfig.model_validate(SHORT)
    rec = execute_run(run_id(cfg), cfg.model_dump(mode="json"), nan_error_simulate)
    assert rec["status"] == "diverged"
    assert rec["reason"] == "non-finite values recorded in e (first at t = 0.02 s, sample 20 of 51)"
    assert rec["arrays"]["q"].shape == (51, 3)  # the data is kept, to look at


def test_nonfinite_reason_flags_infinite_metrics_but_not_undefined_ones():
    finite = {"t": np.arange(3.0), "e": np.zeros((3, 3))}
    assert nonfinite_reason(finite, {"settling_time": math.nan, "torque_norm_l2": 1.0}) is None  # nan = undefined
    assert nonfinite_reason(finite, {"torque_norm_l2": math.inf}) == "metric torque_norm_l2 is infinite"
    assert "in q (first at t = 2 s, sample 2 of 3)" in nonfinite_reason({**finite, "q": np.array([0, 1, -np.inf])}, {})


def test_a_run_that_diverges_at_t_0_still_records_its_first_sample():
    base = RunConfig.model_validate(SHORT)
    # validation now rejects an infinite gain, so build the broken config without it
    cfg = base.model_copy(update={"controller": base.controller.model_copy(update={"lambda_0": math.inf})})
    result = simulate(cfg)
    assert result.status == "diverged" and result.t_stop == 0.0
    assert result.t.shape == (1,) and result.t[0] == 0.0
    np.testing.assert_array_equal(result.q[0], cfg.robot.q0)


# --- a script without the main guard --------------------------------------------------------------

UNGUARDED = """\
from tsm_pipeline import Study
from tsm_pipeline.pipeline.runner import run_planned

study = Study(name="script", base={{"simulation": {{"t_final": 0.05}},
                                   "evaluation": {{"torque_window": [0, 0.05], "error_window": [0, 0.05]}}}})
run_planned(study.expand(), {store!r}, jobs=2, floor=False)
print("stored")
"""


def test_a_script_without_the_main_guard_stops_at_once_naming_the_guard(tmp_path):
    script = tmp_path / "unguarded.py"
    store = tmp_path / "r.h5"
    script.write_text(UNGUARDED.format(store=str(store)))
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=180,
                          start_new_session=True)
    assert proc.returncode != 0 and "stored" not in proc.stdout
    assert 'if __name__ == "__main__":' in proc.stderr and "RunnerError" in proc.stderr, proc.stderr
    assert "out of memory" not in proc.stderr
    assert not store.exists()  # nothing was run or stored
    guarded = tmp_path / "guarded.py"
    body = UNGUARDED.format(store=str(store)).splitlines()
    guarded.write_text("\n".join(body[:3] + ['if __name__ == "__main__":'] + [f"    {line}" for line in body[3:]]))
    ok = subprocess.run([sys.executable, str(guarded)], capture_output=True, text=True, timeout=180)
    assert ok.returncode == 0 and "stored" in ok.stdout, ok.stderr


def _hold_first_compile(name, seconds, out):
    import time as _t

    from tsm_pipeline.pipeline.runner import first_compile

    with first_compile(name):
        start = _t.monotonic()
        _t.sleep(seconds)
        end = _t.monotonic()
    with first_compile(name):  # the second call in this process takes no lock
        again = _t.monotonic()
    out.put((start, end, again))


def test_workers_compile_an_entry_one_after_the_other_and_then_take_no_lock(tmp_path, monkeypatch):
    """On a cold cache the second worker waits for the first compile of a loop and loads it, instead of compiling it
    at the same time (first_compile): the holders of one name never overlap."""
    import multiprocessing as mp

    name = f"test-{tmp_path.name}"
    ctx = mp.get_context("fork")
    out = ctx.Queue()
    procs = [ctx.Process(target=_hold_first_compile, args=(name, 0.4, out)) for _ in range(2)]
    for p in procs:
        p.start()
    spans = sorted(out.get(timeout=30) for _ in procs)
    for p in procs:
        p.join(timeout=30)
    (s1, e1, a1), (s2, e2, a2) = spans
    assert e1 <= s2 and a1 < s2 + 0.4  # serialised; the first's second call did not wait for the other holder


def test_the_first_run_of_each_controller_goes_first_and_the_rest_keep_their_order():
    """On a cold cache the two workers start on different controllers' loops (runner._first_of_each_law): the first
    run of each kind leads, in its order, and every other run follows in the order it had (longest first)."""
    from types import SimpleNamespace

    from tsm_pipeline.pipeline.runner import _first_of_each_law

    kinds = ["tsm", "tsm", "osc", "tsm", "jt_pd", "osc"]
    runs = [SimpleNamespace(config=SimpleNamespace(controller=SimpleNamespace(kind=k)), n=i)
            for i, k in enumerate(kinds)]
    assert [r.n for r in _first_of_each_law(runs)] == [0, 2, 4, 1, 3, 5]
    assert _first_of_each_law([]) == []
