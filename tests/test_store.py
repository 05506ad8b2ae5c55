"""The HDF5 result store: typed index, time series, atomic commits that survive kill -9, the writer lock."""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import textwrap
import threading
import time

import h5py
import numpy as np
import pandas as pd
import pytest

from tsm_pipeline import ResultStore, paper, simulate
from tsm_pipeline.config.identity import run_id
from tsm_pipeline.config.schemas import RunConfig
from tsm_pipeline.pipeline.runner import execute_run
from tsm_pipeline.store import StoreError, StoreLocked, Table

TESTS = os.path.dirname(os.path.abspath(__file__))


def fake_record(i: int, n: int = 200, status: str = "ok", kind: str = "tsm") -> dict:
    """A synthetic worker record whose arrays encode i (so data can be checked after a crash)."""
    eps = "epsilon" if kind == "tsm" else "epsilon_R"
    cfg = RunConfig.model_validate({"controller": {"kind": kind, eps: 0.01 * (i + 1)},
                                    "simulation": {"seed": i}})
    t = np.arange(n) * 1e-3
    arrays = {"t": t, "q": np.full((n, 3), float(i)), "qd": np.ones((n, 3)), "v": np.ones((n, 3)) * i,
              "e": np.zeros((n, 3)), "e_hat": np.zeros((n, 3)), "s": np.zeros((n, 3)), "A": t * i,
              "v_peak": np.ones(n), "cum": np.cumsum(np.ones((n, 3)), axis=0)}
    ok = status != "failed"
    rec = {"run_id": run_id(cfg), "config": cfg.model_dump(mode="json"), "status": status, "reason": None,
           "t_stop": float(t[-1]), "steps": n, "sim_wall_time": 0.01, "run_time": 0.02, "host": "h",
           "package_version": "0", "git_commit": None, "started": "s", "finished": "f",
           "arrays": arrays if ok else {},
           "metrics": {"torque_norm_l2": float(i), "max_abs_ee": 1e-3 * i} if ok else {},
           "diagnostics": {"norm_J": t + i} if ok else {}}
    if not ok:
        rec.update(error="FloatingPointError: boom", traceback="Traceback ...\nFloatingPointError: boom")
    return rec


def commit(store: ResultStore, recs, study="st"):
    with store.writer() as w:
        for rec in recs:
            w.add(rec)
        w.set_study_members(study, [*w.members_of(study), *((r["run_id"], "c", 0) for r in recs)])


def test_committed_runs_round_trip(tmp_path):
    store = ResultStore(tmp_path / "r.h5")
    recs = [fake_record(i) for i in range(3)]
    commit(store, recs)
    idx = store.index()
    assert list(idx.run_id) == [r["run_id"] for r in recs]
    assert list(idx.study) == ["st"] * 3 and list(idx.status) == ["ok"] * 3
    assert idx["controller.epsilon"].tolist() == [0.01, 0.02, 0.03]
    assert idx["metrics.torque_norm_l2"].tolist() == [0.0, 1.0, 2.0]
    rid = recs[2]["run_id"]
    ts = store.timeseries(rid)
    assert ts.index.name == "t" and len(ts) == 200
    assert list(ts.columns[:6]) == ["q1", "q2", "q3", "qd1", "qd2", "qd3"]
    assert {"e_hat1", "s3", "A", "v_peak", "cum_v", "cum_v2", "cum_tv"} <= set(ts.columns)
    np.testing.assert_array_equal(ts["q2"].to_numpy(), np.full(200, 2.0))
    assert store.config(rid) == RunConfig.model_validate(recs[2]["config"])
    assert store.metrics(rid) == {"torque_norm_l2": 2.0, "max_abs_ee": 2e-3}
    np.testing.assert_array_equal(store.diagnostics(rid)["norm_J"].to_numpy(), recs[2]["diagnostics"]["norm_J"])
    assert store.resolve(rid[:6]) == rid


# --- the recorded-data contract ----------------------------------------------------------------

SHORT_RUN = {"simulation": {"t_final": 0.05}, "evaluation": {"torque_window": [0, 0.05], "error_window": [0, 0.05]}}


def _stored(tmp_path, controllers) -> tuple[ResultStore, dict[str, RunConfig]]:
    """A store of short real runs (t_final 0.05 s) written by the runner's worker function."""
    store, cfgs = ResultStore(tmp_path / "r.h5"), {}
    with store.writer() as w:
        for ctl in controllers:
            cfg = RunConfig.model_validate({**SHORT_RUN, "controller": ctl})
            cfgs[run_id(cfg)] = cfg
            w.add(execute_run(run_id(cfg), cfg.model_dump(mode="json")))
        w.set_study_members("st", [(rid, "c", 0) for rid in cfgs])
    return store, cfgs


@pytest.mark.parametrize("controller", [paper.C312, paper.C325, paper.C45], ids=lambda c: c.case)
def test_timeseries_has_exactly_the_columns_and_values_of_to_frame(tmp_path, controller):
    store, cfgs = _stored(tmp_path, [controller.config])
    (rid, cfg), = cfgs.items()
    expected = simulate(cfg).to_frame()
    got = store.timeseries(rid)
    assert list(got.columns) == list(expected.columns)
    pd.testing.assert_frame_equal(got, expected)
    pd.testing.assert_frame_equal(store.result(rid).to_frame(), expected)


def _plain_h5py_run(store: ResultStore, rid: str) -> tuple[dict, dict, h5py.File]:
    """What a plain h5py user does: find the run's shard in the catalogue's index, read its record and
    the shard's contract (no tsm code). The caller closes the shard."""
    with h5py.File(store.path, "r") as f:
        runs = f["index/runs"]
        ids = runs["run_id::categories"].asstr()[()][runs["run_id"][()]]
        shards = runs["shard::categories"].asstr()[()][runs["shard"][()]] if "shard::categories" in runs else None
        shard = shards[list(ids).index(rid)] if shards is not None else runs["shard"].asstr()[()]
        assert f["index/runs/metrics.max_abs_ee"].attrs["units"] == "m"
    g = h5py.File(store.path.parent / shard, "r")
    return json.loads(g[f"runs/{rid}/record"].asstr()[()]), json.loads(g["contract"].asstr()[()]), g


def test_a_shard_read_with_plain_h5py_carries_columns_units_and_descriptions(tmp_path):
    store, cfgs = _stored(tmp_path, [paper.C312.config, paper.C45.config])
    tsm, baseline = cfgs
    rec, contract, g = _plain_h5py_run(store, tsm)
    with g:
        layout = rec["layout"]["series"]
        assert layout["q"]["columns"] == ["q1", "q2", "q3"] and layout["q"]["units"] == ["rad"] * 3
        assert layout["e"]["units"] == ["m", "m", "1/rad"]
        assert layout["s"]["units"] == ["m/s", "m/s", "1/(rad s)"]  # s of (3.10)
        assert layout["cum"]["columns"] == ["cum_v", "cum_v2", "cum_tv"]
        assert layout["cum"]["units"] == ["N m s", "N^2 m^2 s", "N m"]
        assert contract["metrics"]["torque_norm_l2"]["units"] == "N m s^1/2"
        assert contract["metrics"]["floor_torque_norm_integral"]["units"] == "N m s"
        assert rec["layout"]["diagnostics"]["norm_D"]["units"] == ["N m"]
        assert set(rec["metrics"]) >= {"torque_norm_l2", "floor_torque_norm_integral"}
        # every recorded array: one label and one unit per row of its block, and a description in the contract
        run = g[f"runs/{tsm}"]
        for part in ("series", "diagnostics"):
            assert len(rec["layout"][part]) > 5
            for name, item in rec["layout"][part].items():
                assert contract["series"][name]["description"], name
                block = run[item["dataset"]]
                rows = block[item["row"]: item["row"] + len(item["columns"])]
                assert len(item["columns"]) == len(item["units"]) == rows.shape[0], name
                assert rows.shape[1] == len(run[rec["layout"]["series"]["t"]["dataset"]][0])  # on the t grid
        assert all(contract["metrics"][name]["description"] for name in rec["metrics"])
        # the q rows of the block are the simulated q (independent of the reader's slicing)
        q = layout["q"]
        np.testing.assert_array_equal(run[q["dataset"]][q["row"]: q["row"] + 3].T, simulate(cfgs[tsm]).q)
    rec, _, g = _plain_h5py_run(store, baseline)
    with g:
        layout = rec["layout"]["series"]
        assert layout["e_hat"]["columns"] == ["e_hat1", "e_hat2"]  # the baseline's e^e only
        assert layout["s"]["units"] == ["rad/s"] * 3  # the filtered joint-velocity error r of (4.5)


def test_a_record_outside_the_contract_is_refused_before_it_is_buffered(tmp_path):
    rec = fake_record(0)
    rec["arrays"]["q_star"] = rec["arrays"]["q"]
    with ResultStore(tmp_path / "r.h5").writer() as w:
        with pytest.raises(ValueError, match=r"\['q_star'\] are not declared"):
            w.add(rec)
    assert not (tmp_path / "r.h5").exists()


def test_index_columns_are_typed(tmp_path):
    store = ResultStore(tmp_path / "r.h5")
    commit(store, [fake_record(0), fake_record(1, kind="zergeroglu")])
    idx = store.index()
    assert idx["controller.epsilon"].dtype == np.float64
    assert idx["simulation.seed"].dtype == np.int64
    assert idx["steps"].dtype == np.int64
    assert idx["controller.kind"].tolist() == ["tsm", "zergeroglu"]
    assert pd.api.types.is_string_dtype(idx["controller.kind"])
    # a bool that only the TSM branch has: nullable boolean, missing for the baseline
    col = idx["controller.objective"]
    assert pd.api.types.is_bool_dtype(col) and col.iloc[0] and col.isna().iloc[1]
    # a float only the baseline has: NaN for TSM
    assert np.isnan(idx["controller.K"].iloc[0]) and idx["controller.K"].iloc[1] == 245.0


def test_table_round_trip_with_constants_missing_values_and_promotion(tmp_path):
    t = Table().append([{"a": 1, "b": True, "c": "x", "d": 1.5}, {"a": 2, "b": False, "c": None}])
    t = t.append([{"a": 3.5, "e": 7}])  # a: int -> float; e: new int column, missing before
    with h5py.File(tmp_path / "t.h5", "w") as f:
        t.to_h5(f.create_group("t"))
    with h5py.File(tmp_path / "t.h5", "r") as f:
        df = Table.from_h5(f["t"]).to_frame()
    assert df["a"].tolist() == [1.0, 2.0, 3.5] and df["a"].dtype == np.float64
    assert df["b"].tolist()[:2] == [True, False] and pd.isna(df["b"].iloc[2])
    assert df["c"].tolist()[0] == "x" and pd.isna(df["c"].iloc[1])
    assert df["e"].dtype == "Int64" and df["e"].isna().tolist() == [True, True, False]
    one = Table().append([{"k": "same", "n": 4}] * 5)  # constant columns are stored once
    with h5py.File(tmp_path / "c.h5", "w") as f:
        one.to_h5(f.create_group("t"))
        assert f["t/k"].shape == () and f["t/n"].shape == ()
    with h5py.File(tmp_path / "c.h5", "r") as f:
        df = Table.from_h5(f["t"]).to_frame()
    assert df["k"].tolist() == ["same"] * 5 and df["n"].tolist() == [4] * 5 and df["n"].dtype == np.int64


def test_a_column_kind_decided_per_type_is_the_kind_of_every_value():
    """Table.append decides a column's kind once per type of value (table._kinds); the oracle is the kind of
    each value alone (table._kind), on every mix of the types a catalogue row holds."""
    from itertools import combinations

    from tsm_pipeline.store.table import _kind, _kinds

    values = [None, pd.NA, True, np.bool_(False), 3, -(2**63), 2**63, np.int64(7), np.int32(-2), 1.5,
              np.float32(2.5), float("nan"), "x", [1, 2], {"a": 1}]
    for k in (1, 2, 3):
        for mix in combinations(values, k):
            assert _kinds(list(mix) * 2) == {_kind(v) for v in mix} - {None}, mix


def test_a_run_is_invisible_until_its_commit(tmp_path):
    store = ResultStore(tmp_path / "r.h5")
    commit(store, [fake_record(0)])
    with store.writer(max_age=1e9) as w:
        w.add(fake_record(1))
        assert len(store.index()) == 1  # buffered, not visible
        w.commit()
        assert len(store.runs()) == 2  # visible once committed
    assert store.statuses()[fake_record(1)["run_id"]] == "ok"


def test_failed_runs_keep_error_and_traceback(tmp_path):
    store = ResultStore(tmp_path / "r.h5")
    rec = fake_record(5, status="failed")
    commit(store, [rec])
    row = store.index().iloc[0]
    assert row.status == "failed" and row.error == "FloatingPointError: boom"
    assert "Traceback" in store.record(rec["run_id"])["traceback"]
    with pytest.raises(StoreError, match="no time series"):
        store.timeseries(rec["run_id"])


def test_rewriting_a_run_replaces_its_row(tmp_path):
    store = ResultStore(tmp_path / "r.h5")
    failed = fake_record(1, status="failed")
    commit(store, [fake_record(0), failed])
    commit(store, [fake_record(1)], study="other")
    runs = store.runs()
    assert len(runs) == 2 and runs.set_index("run_id").loc[failed["run_id"], "status"] == "ok"
    idx = store.index()  # the run is listed once per study it belongs to
    assert sorted(idx[idx.run_id == failed["run_id"]].study) == ["other", "st"]


def test_study_members_are_replaced_not_accumulated(tmp_path):
    store = ResultStore(tmp_path / "r.h5")
    a, b = fake_record(0), fake_record(1)
    commit(store, [a, b])
    with store.writer() as w:
        w.set_study_members("st", [(b["run_id"], "only", 0)])
    idx = store.index()
    assert idx.run_id.tolist() == [b["run_id"]] and idx.case.tolist() == ["only"]
    assert len(store.runs()) == 2  # the run stays in the store


def test_a_commit_without_changes_does_not_touch_the_file(tmp_path):
    store = ResultStore(tmp_path / "r.h5")
    commit(store, [fake_record(0)])
    before = os.stat(store.path).st_mtime_ns, os.stat(store.path).st_ino
    with store.writer() as w:
        w.set_study_members("st", w.members_of("st"))
    assert (os.stat(store.path).st_mtime_ns, os.stat(store.path).st_ino) == before


def test_missing_store_is_a_clear_error(tmp_path):
    with pytest.raises(StoreError, match="no result store at"):
        ResultStore(tmp_path / "nope.h5").index()


def test_runs_are_few_hdf5_objects_and_keep_float32_and_absent_series(tmp_path):
    """A run is a record plus one block per part and dtype (not a dataset per series); a run recorded as
    float32, without some series, or without any series round-trips as it was recorded."""
    store = ResultStore(tmp_path / "r.h5")
    full, single, bare = fake_record(0), fake_record(1), fake_record(2)
    single["arrays"] = {k: (v if k == "t" else v.astype(np.float32)) for k, v in single["arrays"].items()
                        if k in ("t", "q", "e")}
    bare["arrays"], bare["diagnostics"] = {}, {}
    commit(store, [full, single, bare])
    with h5py.File(store.path.parent / store.index().shard.iloc[0], "r") as f:
        objects = []
        f["runs"].visit(objects.append)
        assert len(objects) <= 3 * 4  # per run: its group, record, series (+ series1 for float32), diagnostics
    got = store.arrays(single["run_id"])
    assert sorted(got) == ["e", "q", "t"] and got["q"].dtype == np.float32 and got["t"].dtype == np.float64
    np.testing.assert_array_equal(got["q"], single["arrays"]["q"])
    ts = store.timeseries(single["run_id"])
    assert list(ts.columns) == ["q1", "q2", "q3", "e1", "e2", "e3"]
    assert store.record(bare["run_id"])["arrays"] == [] and store.metrics(bare["run_id"]) == bare["metrics"]
    with pytest.raises(StoreError, match="no time series"):
        store.timeseries(bare["run_id"])
    with pytest.raises(StoreError, match="without the series"):
        store.result(single["run_id"])
    np.testing.assert_array_equal(store.arrays(full["run_id"])["cum"], full["arrays"]["cum"])


# --- crash safety ----------------------------------------------------------------------------

WRITER = textwrap.dedent(
    f"""
    import sys
    sys.path.insert(0, {TESTS!r})
    from test_store import fake_record
    from tsm_pipeline.store import ResultStore

    store = ResultStore(sys.argv[1])
    start, batches, per, max_log = int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[6])
    with store.writer(max_age=1e9, max_log=max_log) as w:
        print("ready", flush=True)
        for b in range(batches):
            ids = []
            for i in range(per):
                rec = fake_record(start + b * per + i, n=int(sys.argv[5]))
                ids.append(rec["run_id"])
                w.add(rec)
            w.set_study_members("st", [*w.members_of("st"), *((rid, "c", 0) for rid in ids)])
            w.commit()
            print("committed", " ".join(ids), flush=True)
    """
)


def writer_process(path, start, batches, per, n, fault=None, max_log=64):
    env = dict(os.environ)
    env.pop("TSM_STORE_FAULT", None)
    if fault:
        env["TSM_STORE_FAULT"] = fault
    argv = [str(path), str(start), str(batches), str(per), str(n), str(max_log)]
    return subprocess.Popen([sys.executable, "-c", WRITER, *argv],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def check_store(store: ResultStore, expected_ids: list[str]) -> None:
    """The store opens, lists exactly ``expected_ids`` and every run's data is intact."""
    idx = store.index()
    assert sorted(idx.run_id) == sorted(expected_ids)
    for rid in expected_ids:
        i = int(store.config(rid).simulation.seed)
        ts = store.timeseries(rid)
        assert (ts["q1"] == float(i)).all() and (ts["v3"] == float(i)).all()


# (write point, the writer's max_log, the hit of the point that kills, the commit it is in). A commit appends
# a log entry, except the first of a store, which writes its base; max_log=0 makes every commit compact the
# catalogue; max_log=1 makes the third commit compact the entry before it into the base.
KILL_POINTS = [("commit", 64, 2, 2), ("shard", 64, 2, 2), ("shard-written", 64, 2, 2), ("shard-renamed", 64, 2, 2),
               ("log", 64, 1, 2), ("log-written", 64, 1, 2), ("log-renamed", 64, 1, 2),
               ("catalogue", 0, 2, 2), ("catalogue-written", 0, 2, 2), ("catalogue-replaced", 0, 2, 2),
               ("catalogue", 1, 2, 3), ("catalogue-replaced", 1, 2, 3), ("log-pruned", 1, 1, 3)]
PUBLISHED = {"log-renamed", "catalogue-replaced", "log-pruned"}  # the killed commit is on disk already
# One point of each file the commit writes stays in the fast loop; every point runs with the slow tests (CI).
FAST_POINTS = {("shard", 64, 2, 2), ("log-renamed", 64, 1, 2), ("catalogue-replaced", 1, 2, 3)}


@pytest.mark.parametrize(("point", "max_log", "hit", "nth"),
                         [p if p in FAST_POINTS else pytest.param(*p, marks=pytest.mark.slow) for p in KILL_POINTS],
                         ids=lambda v: str(v))
def test_kill_9_during_a_commit_never_corrupts_committed_runs(tmp_path, point, max_log, hit, nth):
    store = ResultStore(tmp_path / "r.h5")
    fault = f"{point}:{hit}"
    proc = writer_process(store.path, 0, 3, 4, 300, fault=fault, max_log=max_log)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL, err
    committed = [rid for line in out.splitlines() for rid in line.split()[1:]]
    assert len(committed) == 4 * (nth - 1)  # only the batches before the killed commit were reported committed
    killed = [fake_record(i)["run_id"] for i in range(4 * (nth - 1), 4 * nth)]
    # after the rename the killed batch is published even though the writer never said so
    published = committed + (killed if point in PUBLISHED else [])
    check_store(store, published)
    # the lock died with the writer; the next writer cleans up and carries on
    proc = writer_process(store.path, 100, 1, 2, 50)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    later = [rid for line in out.splitlines() if line.startswith("committed") for rid in line.split()[1:]]
    check_store(store, published + later)
    leftovers = [p.name for p in tmp_path.rglob("*") if p.name.endswith((".partial", ".tmp.h5", ".tmp"))]
    assert not leftovers
    shards = {p.name for p in store.shard_dir.glob("*.h5")}
    assert shards == {rel.split("/")[-1] for rel in store.runs().shard}  # the killed writer's orphan shard went


@pytest.mark.slow
def test_kill_9_at_random_times_keeps_every_reported_commit(tmp_path):
    rng = random.Random(20261213)
    store = ResultStore(tmp_path / "r.h5")
    reported: list[str] = []
    start = 0
    for _ in range(6):
        proc = writer_process(store.path, start, 50, 3, 2000)
        assert proc.stdout.readline() == "ready\n"  # imported and holding the lock (import time varies with load)
        time.sleep(rng.uniform(0.1, 1.3))  # a commit takes ~0.3 s: kills land mid-commit or between commits
        proc.send_signal(signal.SIGKILL)
        out, _ = proc.communicate(timeout=60)
        reported += [rid for line in out.splitlines() if line.startswith("committed") for rid in line.split()[1:]]
        start += 150
        idx = store.index() if store.exists() else pd.DataFrame({"run_id": []})
        stored = set(idx.run_id)
        assert set(reported) <= stored  # nothing reported committed is lost
        assert len(stored) % 3 == 0  # only whole batches are ever visible
    check_store(store, sorted(set(store.index().run_id)))
    assert reported


# --- the lock --------------------------------------------------------------------------------


def test_a_second_writer_stops_at_once_with_a_clear_message(tmp_path):
    store = ResultStore(tmp_path / "r.h5")
    with store.writer():
        with pytest.raises(StoreLocked, match=r"being written by another tsm run \(pid \d+ .*--wait"):
            store.writer().__enter__()
        assert store.lock_path.read_text().startswith(f"pid {os.getpid()}")


def test_a_waiting_writer_proceeds_when_the_lock_is_released(tmp_path):
    store = ResultStore(tmp_path / "r.h5")
    first = store.writer()
    first.__enter__()
    threading.Timer(0.5, first.__exit__, (None, None, None)).start()
    waited = []
    t0 = time.monotonic()
    with store.writer(wait=True, on_wait=waited.append) as w:
        w.add(fake_record(0))
    assert time.monotonic() - t0 >= 0.4 and waited
    with store.writer():
        pass
    first.__enter__()
    try:
        with pytest.raises(StoreLocked, match="gave up after 0.3 s"):
            store.writer(wait=0.3).__enter__()
    finally:
        first.__exit__(None, None, None)


def test_readers_do_not_need_the_lock(tmp_path):
    store = ResultStore(tmp_path / "r.h5")
    commit(store, [fake_record(0)])
    with store.writer():
        assert len(store.index()) == 1
        assert run_id(store.config(store.index().run_id[0])) == store.index().run_id[0]


def test_the_lock_of_a_killed_writer_is_released(tmp_path):
    store = ResultStore(tmp_path / "r.h5")
    script = "import sys, time\nfrom tsm_pipeline import ResultStore\nw = ResultStore(sys.argv[1]).writer()\n" \
             "w.__enter__(); print('locked', flush=True); time.sleep(60)"
    proc = subprocess.Popen([sys.executable, "-c", script, str(store.path)], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "locked"
    with pytest.raises(StoreLocked):
        store.writer().__enter__()
    proc.kill()
    proc.wait()
    with store.writer():
        pass


# --- the catalogue log ------------------------------------------------------------------------


def _same_state(a: ResultStore, b: ResultStore) -> None:
    pd.testing.assert_frame_equal(a.index().drop(columns="shard"), b.index().drop(columns="shard"))
    pd.testing.assert_frame_equal(a.runs().drop(columns="shard"), b.runs().drop(columns="shard"))
    assert a.study_specs() == b.study_specs() and a.run_ids() == b.run_ids()


@pytest.mark.slow
def test_the_log_gives_the_catalogue_a_full_rewrite_gives(tmp_path):
    """The same commits into a store that rewrites its catalogue at every commit (max_log=0, the format-2
    scheme), one that only appends to its log, and one that compacts every third commit: after each
    commit the three read the same."""
    stores = {n: ResultStore(tmp_path / f"{n}.h5") for n in (0, 2, 64)}
    ids = [fake_record(i)["run_id"] for i in range(8)]
    steps = [
        lambda w: [w.add(fake_record(i)) for i in range(3)]
        and w.set_study_members("a", [(r, "c", 0) for r in ids[:3]]),
        lambda w: w.set_study_spec("a", {"name": "a", "grid": [1]}),
        lambda w: [w.add(fake_record(i)) for i in (3, 4)]
        and w.set_study_members("b", [(r, "k", 1) for r in ids[2:5]]),
        lambda w: w.add(fake_record(1, status="failed")),  # a run rewritten: its row is replaced, moved to the end
        lambda w: w.remove_runs([ids[2]]),  # held by a and b: both memberships go
        lambda w: w.set_study_members("a", [(ids[2], "c", 0), (ids[0], "c", 0)]),  # re-listed, not stored: hidden
        lambda w: w.add(fake_record(2)),  # stored again: listed by a only (b's row went with the removal)
        lambda w: w.set_study_members("b", []) or w.set_study_spec("b", {"name": "b"}),
        lambda w: [w.add(fake_record(i, kind="zergeroglu")) for i in (5, 6)],  # new columns appear
        lambda w: w.set_study_members("a", []),  # a study without members keeps no spec
    ]
    for step in steps:
        for n, store in stores.items():
            with store.writer(max_log=n) as w:
                step(w)
        _same_state(stores[0], stores[64])
        _same_state(stores[0], stores[2])
    assert len(os.listdir(f"{stores[64].path}.log")) == len(steps) - 1  # the first commit wrote the base
    assert sorted(stores[0].index().study) == []
    assert len(stores[0].runs()) == 7
    np.testing.assert_array_equal(stores[2].timeseries(ids[2])["q1"].to_numpy(), np.full(200, 2.0))


@pytest.mark.slow
def test_readers_see_whole_commits_while_the_writer_compacts(tmp_path):
    """A reader polling a store that a writer subprocess commits to (compacting every other commit) sees
    only whole batches, and every run it lists resolves to its data."""
    store = ResultStore(tmp_path / "r.h5")
    # 400 commits: enough that the reader's first, slow reads (cold imports and caches on a fresh machine) do not
    # outlast the writer (150 gave 2 overlapping reads on a fresh clone, where 3 were asked for)
    proc = writer_process(store.path, 0, 400, 3, 50, max_log=1)
    seen, live = set(), 0
    try:
        assert proc.stdout.readline() == "ready\n"
        while proc.poll() is None or not seen:
            if not store.exists():
                continue
            runs = store.runs()
            assert len(runs) % 3 == 0 and set(runs.run_id) >= seen  # whole batches, never fewer than before
            seen = set(runs.run_id)
            for rid, seed in runs.sort_values("simulation.seed")[["run_id", "simulation.seed"]].tail(3).to_numpy():
                assert (store.timeseries(rid, series=("q",))["q1"] == seed).all()
            live += proc.poll() is None
    finally:
        out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert live >= 3, live  # reads overlapped the commits (the writer compacts every other one)
    assert set(store.run_ids()) == {fake_record(i)["run_id"] for i in range(1200)}
