"""The ``recording:`` section (issue 13 item 5): which series a run stores, the diagnostics, float32 storage, metrics
only. Storage only: metrics and ids at the defaults are what they were, and a read of what was not stored says so."""

from __future__ import annotations

import math
import struct
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from pydantic import ValidationError

from tsm_pipeline import ResultStore, run_id, simulate
from tsm_pipeline.config.schemas import SERIES_NAMES, RunConfig
from tsm_pipeline.config.series import SERIES, layout, row_width
from tsm_pipeline.pipeline.cost import run_bytes
from tsm_pipeline.pipeline.runner import execute_run
from tsm_pipeline.report.build import build_report
from tsm_pipeline.sim.contract import DIAGNOSTICS
from tsm_pipeline.store import SeriesNotStored

TSM = str(Path(sys.executable).with_name("tsm"))
SHORT = {"simulation": {"t_final": 0.05}, "evaluation": {"torque_window": [0, 0.05], "error_window": [0, 0.05]}}
SPARSE = {"series": ["v", "e"], "dtype": "float32"}  # t comes with them
METRICS_ONLY = {"series": "none", "diagnostics": False}
SPEC = f"""\
name: rec
base: {SHORT}
cases:
  full: {{}}
  sparse: {{recording: {SPARSE}}}
  metrics_only: {{recording: {METRICS_ONLY}}}
  diag_only: {{recording: {{series: []}}}}
"""


def cfg(**recording) -> RunConfig:
    return RunConfig.model_validate({**SHORT, "recording": recording})


# --- the schema ---------------------------------------------------------------------------------


@pytest.mark.parametrize("controller, e_dim, s_dim", [("tsm", 3, 3), ("zergeroglu", 2, 3), ("osc", 2, 2)])
def test_a_result_holds_each_declared_series_with_its_declared_components(controller, e_dim, s_dim):
    """One declaration (config.series.SERIES) lays out the loop's recorded row and the result: each array has the
    components the declaration and the controller give, and the samples are where the loop wrote them."""
    res = simulate({**SHORT, "controller": {"kind": controller}})
    widths = {"q": 3, "qd": 3, "v": 3, "e": 3, "e_hat": e_dim, "s": s_dim, "cum": 3, "v_cmd": 3}
    assert list(res.series) == list(SERIES_NAMES)
    for s in SERIES:
        arr = res.series[s.name]
        assert arr.shape == ((len(res.t),) if s.scalar else (len(res.t), widths[s.name])), s.name
    assert np.allclose(np.diff(res.t), RunConfig().simulation.record_period)  # t is t, not a neighbour's column
    assert np.allclose(res.q[0], RunConfig().robot.q0) and np.all(res.cum[:, 0] >= 0)
    assert res.A[0] == pytest.approx(0.0)  # A(q(0)) = 0 at q_rest = q(0)
    assert list(res.to_frame().columns) == [c for s in SERIES[1:] for c in s.columns[: (1 if s.scalar else
                                                                                      widths[s.name])]]


def test_the_recorded_row_follows_the_number_of_joints():
    """A row holds one component per joint of the per-joint series (the task vectors of the extended task too: m + r
    = n) and every column of the others (n = 5: 41 floats); a result keeps the components its controller uses."""
    at = layout(5, {"seen_task": 2, "shown_s": 3})
    assert at["q"] == slice(1, 6) and at["qd"] == slice(6, 11) and at["e"] == slice(16, 21)
    assert at["e_hat"] == slice(21, 23) and at["s"] == slice(26, 29) and at["A"] == 31 and at["v_peak"] == 32
    assert at["cum"] == slice(33, 36) and at["v_cmd"] == slice(36, 41) and row_width(5) == 41 and row_width(3) == 27
    e = next(s for s in SERIES if s.name == "e")
    assert e.layout(5, "tsm") == (("e1", "e2", "e3", "e4", "e5"), ("m", "m", "1/rad", "1/rad", "1/rad"))


def test_an_unknown_series_is_an_error_naming_the_field_the_names_and_the_valid_ones():
    with pytest.raises(ValidationError) as info:
        cfg(series=["e", "tau", "qdd"])
    text = str(info.value)
    assert "recording.series" in text and "['tau', 'qdd']" in text
    assert "t, q, qd, v, e, e_hat, s, A, v_peak, cum, v_cmd" in text


@pytest.mark.parametrize("recording, field", [({"dtype": "float16"}, "dtype"), ({"series": "some"}, "series"),
                                               ({"series": None}, "series"), ({"diagnostic": False}, "diagnostic")])
def test_other_bad_recording_values_name_their_field(recording, field):
    with pytest.raises(ValidationError) as info:
        cfg(**recording)
    assert f"recording.{field}" in str(info.value)


def test_one_stored_set_has_one_spelling():
    assert cfg(series=["e", "v", "e"]).recording.series == ("t", "v", "e")  # SERIES order, t added, once
    assert cfg(series=list(reversed(SERIES_NAMES))).recording.series == "all"
    assert cfg(series=[]).recording.series == cfg(series="none").recording.series == "none"
    assert run_id(cfg(series=[])) == run_id(cfg(series="none"))


# --- run identity --------------------------------------------------------------------------------


def test_the_default_recording_keeps_every_run_id():
    assert run_id(RunConfig()) == "686b71bd63e5ae94"  # pinned before the recording section existed
    spelled = {"recording": {"series": "all", "diagnostics": True, "dtype": "float64"}}
    assert run_id(spelled) == run_id({"recording": {"series": list(SERIES_NAMES)}}) == "686b71bd63e5ae94"


def test_each_recording_option_gives_a_new_id_and_equal_sets_the_same():
    ids = {run_id(cfg(**r)) for r in ({}, {"series": ["e"]}, {"series": []}, {"diagnostics": False},
                                      {"dtype": "float32"}, METRICS_ONLY)}
    assert len(ids) == 6
    assert run_id(cfg(series=["v", "t", "e"])) == run_id(cfg(series=["e", "v"]))


def test_the_size_estimate_follows_the_recording():
    full = run_bytes(cfg())
    assert run_bytes(cfg(**METRICS_ONLY)) == 0
    # 37 float64 columns in all (27 of SERIES, 13 diagnostics); float32 halves all but t
    assert run_bytes(cfg(dtype="float32")) == pytest.approx(full * (1 + 39 / 2) / 40)
    assert run_bytes(cfg(series=["e"], diagnostics=False)) == pytest.approx(full * 4 / 40)


# --- the worker record -----------------------------------------------------------------------------


def _bits(metrics: dict) -> dict:
    return {k: struct.pack("<d", v) for k, v in metrics.items()}  # NaN == NaN, and -0.0 != 0.0


@pytest.fixture(scope="module")
def records() -> dict[str, dict]:
    out = {}
    for name, recording in {"full": {}, "sparse": SPARSE, "metrics_only": METRICS_ONLY}.items():
        config = cfg(**recording)
        out[name] = execute_run(run_id(config), config.model_dump(mode="json"))
    return out


def test_metrics_do_not_depend_on_the_recording(records):
    full = records["full"]
    assert full["status"] == "ok" and not any(math.isnan(v) for k, v in full["metrics"].items() if k != "settling_time")
    for name in ("sparse", "metrics_only"):
        assert records[name]["status"] == "ok"
        assert _bits(records[name]["metrics"]) == _bits(full["metrics"]), name


def test_the_record_holds_what_the_recording_keeps(records):
    full, sparse, none = records["full"], records["sparse"], records["metrics_only"]
    assert list(full["arrays"]) == list(SERIES_NAMES) and len(full["diagnostics"]) == len(DIAGNOSTICS)
    assert all(a.dtype == np.float64 for a in full["arrays"].values())
    assert sorted(sparse["arrays"]) == ["e", "t", "v"]
    assert sparse["arrays"]["t"].dtype == np.float64  # the time axis stays exact
    assert sparse["arrays"]["e"].dtype == np.float32 and sparse["arrays"]["v"].dtype == np.float32
    np.testing.assert_array_equal(sparse["arrays"]["t"], full["arrays"]["t"])
    np.testing.assert_array_equal(sparse["arrays"]["e"], full["arrays"]["e"].astype(np.float32))
    assert {a.dtype for a in sparse["diagnostics"].values()} == {np.dtype(np.float32)}
    assert none["arrays"] == {} and none["diagnostics"] == {}


# --- end to end: tsm run, the store, the report ---------------------------------------------------


@pytest.fixture(scope="module")
def store(tmp_path_factory) -> ResultStore:
    work = tmp_path_factory.mktemp("recording")
    (work / "rec.yaml").write_text(SPEC)
    path = work / "results.h5"
    proc = subprocess.run([TSM, "run", str(work / "rec.yaml"), "--store", str(path), "--jobs", "2"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return ResultStore(path)


def _id(store: ResultStore, case: str) -> str:
    idx = store.index()
    return idx.loc[idx["case"] == case, "run_id"].item()


def test_tsm_run_stores_each_recording_as_asked(store):
    idx = store.index()
    assert set(idx["status"]) == {"ok"} and len(idx) == 4
    metrics = idx.set_index("case").filter(like="metrics.")
    for case in ("sparse", "metrics_only", "diag_only"):  # the same metrics, to the bit, from the index too
        assert _bits(metrics.loc[case].to_dict()) == _bits(metrics.loc["full"].to_dict()), case
    stored = {case: store.record(_id(store, case)) for case in ("full", "sparse", "metrics_only", "diag_only")}
    every_diagnostic = sorted(d.name for d in DIAGNOSTICS)
    assert stored["full"]["arrays"] == sorted(SERIES_NAMES) and stored["full"]["diagnostics"] == every_diagnostic
    assert stored["sparse"]["arrays"] == ["e", "t", "v"] and stored["sparse"]["diagnostics"] == every_diagnostic
    assert stored["metrics_only"]["arrays"] == [] and stored["metrics_only"]["diagnostics"] == []
    assert stored["diag_only"]["arrays"] == ["t"] and stored["diag_only"]["diagnostics"] == every_diagnostic
    assert all(len(stored[case]["metrics"]) == len(stored["full"]["metrics"]) for case in stored)
    with h5py.File(store.path.parent / idx.set_index("case").loc["sparse", "shard"]) as f:  # float32 on disk
        blocks = f[f"runs/{_id(store, 'sparse')}"]
        assert {blocks[name].dtype for name in blocks if name != "record"} >= {np.dtype(np.float32)}


def test_float32_is_read_back_as_float32(store):
    rid, full = _id(store, "sparse"), _id(store, "full")
    arrays = store.arrays(rid)
    assert arrays["e"].dtype == np.float32 and arrays["t"].dtype == np.float64
    ts = store.timeseries(rid)
    assert list(ts.columns) == ["v1", "v2", "v3", "e1", "e2", "e3"] and ts["e1"].dtype == np.float32
    np.testing.assert_array_equal(ts["e1"], store.timeseries(full)["e1"].astype(np.float32))
    assert store.diagnostics(rid)["lambda_min"].dtype == np.float32


@pytest.mark.parametrize("case, read, missing", [
    ("sparse", lambda s, rid: s.timeseries(rid, ("e", "q")), "does not store q"),
    ("sparse", lambda s, rid: s.result(rid), "does not store q, qd, e_hat, s, A, v_peak, cum, v_cmd"),
    ("metrics_only", lambda s, rid: s.timeseries(rid), "does not store any time series"),
    ("metrics_only", lambda s, rid: s.diagnostics(rid), "does not store t, diagnostics"),
    ("diag_only", lambda s, rid: s.timeseries(rid, ("e",)), "does not store e"),
])
def test_reading_what_was_not_stored_names_the_run_the_series_and_the_option(store, case, read, missing):
    rid = _id(store, case)
    with pytest.raises(SeriesNotStored) as info:
        read(store, rid)
    text = str(info.value)
    assert f"run {rid}" in text and missing in text and "recording.series" in text
    assert ("recording.diagnostics = false" in text) == (case == "metrics_only")


def test_the_full_run_reads_as_before(store):
    rid = _id(store, "full")
    res = store.result(rid)
    assert _bits({k: float(v) for k, v in res.metrics().items()}) == _bits(
        {k: v for k, v in store.metrics(rid).items() if not k.startswith("floor_")})


def test_the_report_builds_and_says_what_it_skipped(store, tmp_path):
    out = build_report(store.path, tmp_path / "report", studies=["rec"], processes=1)
    text = (tmp_path / "report" / "index.md").read_text()
    assert out.exists() and "failed to build" not in text
    # the overlay of every run against time needs e and cum of each: skipped, with the first run that lacks them
    note = next(line for line in text.splitlines() if "skipped: its series are not stored" in line)
    assert "against time" in note and any(f"run {_id(store, c)} does not store" in note
                                          for c in ("sparse", "metrics_only", "diag_only"))


def test_a_large_study_lists_its_first_runs_and_says_where_the_rest_are(store, tmp_path, monkeypatch):
    monkeypatch.setattr(sys.modules[build_report.__module__], "RUN_ROWS", 3)
    build_report(store.path, tmp_path / "report", studies=["rec"], processes=1)
    text = (tmp_path / "report" / "index.md").read_text()
    table = text[text.index("**The first 3 of the 4 runs of `rec`**"):]
    ids = [rid[:10] for rid in store.index()["run_id"]]
    assert sum(rid in table for rid in ids) == 3
    assert "The other 1 runs are in the store: `tsm ls --study rec`" in table


def test_the_columns_of_a_per_joint_series_follow_n():
    q = next(s for s in SERIES if s.name == "q")
    assert q.layout(3, "tsm") == (("q1", "q2", "q3"), ("rad",) * 3)
    assert q.layout(5, "tsm") == (("q1", "q2", "q3", "q4", "q5"), ("rad",) * 5)
    v_cmd = next(s for s in SERIES if s.name == "v_cmd")
    assert v_cmd.layout(4, "osc")[0][-1] == "v_cmd4"
    with pytest.raises(ValueError, match="series 'cum' has at most 3 components, got 4"):
        next(s for s in SERIES if s.name == "cum").layout(4, "tsm")
