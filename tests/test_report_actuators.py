"""The benchmark under real actuators beside the unlimited benchmark (issue 20, item 3): the two scorecards side by
side, and every controller against itself without the limit, paired over the same draws."""

from __future__ import annotations

import pytest

from tsm_pipeline.pipeline.runner import run_planned
from tsm_pipeline.pipeline.study import Study
from tsm_pipeline.report.actuators import TWINS
from tsm_pipeline.report.build import build
from tsm_pipeline.report.doc import Table
from tsm_pipeline.store import ResultStore

SHORT = {"simulation": {"t_final": 0.05, "dt": 1e-4, "control_period": 1e-4, "record_period": 1e-2},
         "evaluation": {"torque_window": [0, 0.05], "error_window": [0, 0.05]}}
SAMPLE = {"n": 3, "paired": True, "fields": {"uncertainty.X_hat": {"uniform": ["uncertainty.X_lower",
                                                                                "uncertainty.X_upper"]}}}
LAYER, OSC = {"kind": "tsm", "switching": "boundary_layer"}, {"kind": "osc"}


@pytest.fixture(scope="module")
def twins(tmp_path_factory):
    free = Study(name="benchmark", seed=7, base=SHORT, sample=SAMPLE,
                 cases={"layer": {"controller": LAYER}, "osc": {"controller": OSC}})
    limited = Study(name="benchmark_limited", seed=7, base={**SHORT, "hardware": {"torque_limit": [60, 40, 10]}},
                    sample=SAMPLE, cases={"layer": {"controller": LAYER}, "osc": {"controller": {**OSC, "K_d": 300.0}},
                                          "osc_unlimited_gains": {"controller": OSC}})
    path = tmp_path_factory.mktemp("actuators") / "r.h5"
    run_planned([*free.expand(), *limited.expand()], path, jobs=1, floor=False, log=lambda _: None)
    report = build(path, tmp_path_factory.mktemp("out"), studies=["benchmark", "benchmark_limited"], processes=1)
    return ResultStore(path).index(), {b.key: b for b in report.blocks if isinstance(b, Table)}


def test_the_limited_benchmarks_are_declared_twins_of_the_unlimited_ones():
    assert TWINS == {"benchmark_limited": "benchmark", "benchmark_limited_full": "benchmark_full"}


def test_every_controller_is_set_against_itself_without_the_limit_paired_by_sample(twins):
    idx, tables = twins
    rows = {r["controller"]: r for r in tables["actuators_controllers_benchmark_limited"].rows}
    assert set(rows) == {"(3.13),(3.23)", "osc", "osc K_d=300"}
    head = next(k for k in rows["osc"] if k.startswith("torque norm (L2)") and k.endswith("minus unlimited"))
    per = {(s, c): g.set_index("replicate")["metrics.torque_norm_l2"] for (s, c), g in idx.groupby(["study", "case"])}
    for case, controller in (("layer", "(3.13),(3.23)"), ("osc_unlimited_gains", "osc")):
        twin = "osc" if case == "osc_unlimited_gains" else case
        expected = (per[("benchmark_limited", case)] - per[("benchmark", twin)]).to_numpy()
        iv = rows[controller][head]
        assert iv.n == 3 and iv.estimate == pytest.approx(expected.mean(), rel=1e-12, abs=1e-12)
    assert head not in rows["osc K_d=300"] and rows["osc K_d=300"]["failure rate, unlimited"] is None
    table = tables["actuators_controllers_benchmark_limited"]
    assert table.cell(rows["osc K_d=300"], "failure rate, unlimited") == "-"


def test_the_two_scorecards_sit_side_by_side_row_by_row(twins):
    _, tables = twins
    card = tables["actuators_scorecard_benchmark_limited"]
    free = tables["scorecard_benchmark"]
    assert [r["metric"] for r in card.rows] == [r["metric"] for r in free.rows]
    for side, theirs in zip(card.rows, free.rows, strict=True):
        assert side["best without a limit"].startswith(str(theirs["best"]))
