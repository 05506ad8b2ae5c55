"""A researcher's own study (issue 9): metric windows, seeds, vector elements, the report: block, stored
specs, long time series, figures as jobs, and the section generated from a study's structure."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from pydantic import ValidationError
from scipy import stats as sps

from tsm_pipeline import RunConfig, simulate
from tsm_pipeline.pipeline.checks import study_warnings
from tsm_pipeline.pipeline.runner import run_planned
from tsm_pipeline.pipeline.study import Study, StudyError, load_study, replicate_seed
from tsm_pipeline.report.build import build
from tsm_pipeline.report.data import complete_index
from tsm_pipeline.report.doc import Figure, Table, render_markdown
from tsm_pipeline.report.render import FigureJob, render
from tsm_pipeline.report.tables import metrics_table
from tsm_pipeline.store import ResultStore

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
FAST = {"dt": 1e-4, "control_period": 1e-4, "record_period": 1e-2}


def short(t_final: float, **simulation) -> dict:
    """A coarse run of ``t_final`` seconds, its metric windows over the whole run."""
    return {"simulation": {**FAST, "t_final": t_final, **simulation},
            "evaluation": {"torque_window": [0, t_final], "error_window": [0, t_final]}}


def quiet(_text: str) -> None:
    pass


# --- metric windows ---------------------------------------------------------------------------


def test_the_paper_windows_are_the_defaults_and_a_window_outside_the_run_names_the_field_and_the_fix():
    assert RunConfig().evaluation.torque_window == (1.0, 9.0) and RunConfig().evaluation.error_window == (5.0, 9.0)
    with pytest.raises(ValidationError) as exc:
        RunConfig.model_validate({"simulation": {"t_final": 4.0}})
    text = str(exc.value)
    assert "evaluation.torque_window = [1, 9] s is not inside the recorded horizon [0, 4] s" in text
    assert "evaluation.error_window = [5, 9] s" in text and "0 <= a < b <= 4" in text
    with pytest.raises(ValidationError, match=r"evaluation.error_window = \[2, 1\] s is empty"):
        RunConfig.model_validate({**short(3.0), "evaluation": {"error_window": [2, 1]}})


def test_windows_set_where_the_metrics_are_read_and_no_metric_is_nan():
    """The L2 torque reading (1/2) sqrt(int ||v||^2 dt) is additive in its square over adjacent windows."""
    base = short(0.4)
    m = {}
    for window in ((0.0, 0.4), (0.0, 0.2), (0.2, 0.4)):
        r = simulate({**base, "evaluation": {"torque_window": list(window), "error_window": [0, 0.4]}})
        m[window] = r.metrics()
    whole, first, second = (4 * m[w]["torque_norm_l2"] ** 2 for w in ((0.0, 0.4), (0.0, 0.2), (0.2, 0.4)))
    assert first > 0 and second > 0
    assert whole == pytest.approx(first + second, rel=1e-9)
    nan = [name for name, value in m[(0.0, 0.4)].items()
           if isinstance(value, float) and math.isnan(value) and name != "settling_time"]
    assert not nan


def test_validate_warns_when_a_window_ends_before_the_run_and_when_replicates_are_not_random():
    s = Study(name="w", base={**short(0.3), "evaluation": {"torque_window": [0, 0.2], "error_window": [0, 0.3]}},
              replicates=3)
    warnings = study_warnings(s, s.expand())
    assert any("evaluation.torque_window = [0, 0.2] s ends before simulation.t_final = 0.3 s" in w for w in warnings)
    assert any("replicates: 3, but nothing in its runs is random" in w for w in warnings)
    noisy = Study(name="n", base={**short(0.3), "uncertainty": {"noise": {"kind": "white", "std": 1e-4}}},
                  replicates=3)
    assert study_warnings(noisy, noisy.expand()) == []



@pytest.mark.parametrize(("series", "warned"), [(["q"], True), ("none", True), (["e"], False), ("all", False)])
def test_validate_warns_when_a_report_timeseries_figure_needs_a_series_the_runs_do_not_store(series, warned):
    s = Study(name="r", base={**short(0.3), "evaluation": {"torque_window": [0, 0.3], "error_window": [0, 0.3]},
                              "recording": {"series": series}},
              report=[{"y": "ee_norm", "kind": "timeseries"}, {"y": "metrics.max_abs_ee", "x": "case", "kind": "box"}])
    warnings = study_warnings(s, s.expand())
    hit = [w for w in warnings if w.startswith("report[0] draws ee_norm against t from the series ['e']")]
    assert bool(hit) == warned, warnings
    assert not any(w.startswith("report[1]") for w in warnings)

# --- seeds and vector elements ------------------------------------------------------------------


def test_the_study_seed_applies_with_one_replicate_and_only_when_given():
    (seeded,) = Study(name="s", base=short(0.05), seed=5).expand()
    (plain,) = Study(name="s", base=short(0.05)).expand()
    assert seeded.config.simulation.seed == replicate_seed(5, 0)
    assert plain.config.simulation.seed == RunConfig().simulation.seed
    assert seeded.run_id != plain.run_id


def test_a_grid_varies_one_element_of_a_vector_named_as_in_the_index(tmp_path):
    s = Study(name="x", base=short(0.05), grid={"uncertainty.X_hat[0]": [0.45, 0.5]})
    runs = s.expand()
    assert [r.config.uncertainty.X_hat for r in runs] == [(0.45, 0.28, 0.35), (0.5, 0.28, 0.35)]
    assert [r.params for r in runs] == [{"uncertainty.X_hat[0]": 0.45}, {"uncertainty.X_hat[0]": 0.5}]
    with pytest.raises(ValidationError, match=r"uncertainty.X_hat has 3 elements, \[0\] to \[2\]"):
        Study(name="x", base=short(0.05), grid={"uncertainty.X_hat[3]": [0.45]})
    store = ResultStore(tmp_path / "r.h5")
    run_planned(runs, store, jobs=1, floor=False, log=quiet)
    idx = store.index().set_index("run_id")
    assert idx.loc[[r.run_id for r in runs], "uncertainty.X_hat[0]"].tolist() == [0.45, 0.5]


# --- the report: block --------------------------------------------------------------------------


def test_the_report_block_is_checked_against_the_studys_columns_with_did_you_mean(tmp_path):
    spec = tmp_path / "s.yaml"
    spec.write_text("name: s\nbase: {simulation: {t_final: 0.05}, evaluation: {torque_window: [0, 0.05], "
                    "error_window: [0, 0.05]}}\ngrid: {controller.lambda_0: [25.5, 51.0]}\n"
                    "report:\n  - {x: controller.lambda_O, y: metrics.torque_norm_L2}\n"
                    "  - {y: ee_nrom, kind: timeseries}\n  - {x: case, y: status, kind: box}\n")
    with pytest.raises(StudyError) as exc:
        load_study(spec).expand()
    text = str(exc.value)
    assert "report[0].x = 'controller.lambda_O' is not a column of this study's runs" in text
    assert re.search(r"lambda_O' is not a column .*Did you mean [^\n]*'controller.lambda_0'", text)
    assert "Did you mean 'metrics.torque_norm_l2'" in text
    assert "report[1].y = 'ee_nrom'" in text and "'ee_norm'" in text
    assert "report[2].y = 'status' does not hold numbers" in text
    spec.write_text("name: s\nreport:\n  - {x: case, y: metrics.max_abs_ee, kindd: box}\n")
    with pytest.raises(StudyError, match=r"report\[0\]\.kindd.*did you mean 'kind'"):
        load_study(spec)
    spec.write_text("name: s\nreport:\n  - {kind: heatmap, x: case, y: replicate}\n")
    with pytest.raises(StudyError, match="a heatmap needs z"):
        load_study(spec)


# --- a small user study end to end: store, long series, report section --------------------------


@pytest.fixture(scope="module")
def user_store(tmp_path_factory) -> tuple[Path, Study]:
    """A 2 x 2 gain grid with two noisy replicates per point (8 coarse runs of 0.3 s)."""
    study = Study(name="my_grid", description="Two gains, two seeds.", seed=3, replicates=2,
                  base={**short(0.3), "uncertainty": {"noise": {"kind": "white", "std": 1e-4}}},
                  grid={"controller.lambda_0": [25.5, 102.0], "controller.lambda_1": [23.0, 92.0]},
                  report=[{"x": "controller.lambda_0", "y": "metrics.torque_norm_l2", "by": "controller.lambda_1",
                           "kind": "scatter", "logx": True}])
    path = tmp_path_factory.mktemp("user") / "r.h5"
    summary = run_planned(study.expand(), path, jobs=1, log=quiet)
    assert summary.to_run == 8
    return path, study


def test_the_study_spec_is_stored_with_its_members(user_store):
    path, study = user_store
    stored = ResultStore(path).study_specs()["my_grid"]
    assert stored == study.model_dump(mode="json")


def test_a_study_whose_membership_is_removed_keeps_no_spec(tmp_path):
    store = ResultStore(tmp_path / "r.h5")
    with store.writer() as w:
        for name in ("a", "b"):
            w.set_study_members(name, [(f"{name * 16}", "base", 0)])
            w.set_study_spec(name, {"name": name})
        w.commit()
    assert store.study_specs() == {"a": {"name": "a"}, "b": {"name": "b"}}
    with store.writer() as w:
        w.set_study_members("a", [])  # what tsm rm --study a does
        w.commit()
    assert store.study_specs() == {"b": {"name": "b"}}


def test_timeseries_of_several_runs_is_long_form_ready_for_groupby(user_store):
    path, _ = user_store
    store = ResultStore(path)
    ids = store.index().query("study == 'my_grid'")["run_id"].tolist()[:3]
    long = store.timeseries(ids, series=("e", "v"))
    assert list(long.columns[:2]) == ["run_id", "t"] and {"e1", "e2", "v1", "v3"} <= set(long.columns)
    for rid, part in long.groupby("run_id"):
        one = store.timeseries(rid, series=("e", "v"))
        np.testing.assert_array_equal(part["t"].to_numpy(), one.index.to_numpy())
        np.testing.assert_array_equal(part["e1"].to_numpy(), one["e1"].to_numpy())
    assert len(long) == sum(len(store.timeseries(rid, series=("e",))) for rid in ids)


def test_the_generated_section_has_parameter_columns_intervals_and_figures(user_store, tmp_path):
    path, _ = user_store
    report = build(path, tmp_path / "out", studies=["my_grid"], processes=1)
    (points,) = [b for b in report.blocks if isinstance(b, Table) and b.key == "points_my_grid"]
    assert "controller.lambda_0 [1/s^2 m^(1-alpha1)]" in points.columns \
        and "controller.lambda_1 [m^(1-alpha2) s^(alpha2-2)]" in points.columns
    assert len(points.rows) == 4 and all(row["n"] == 2 and row["runs"] == 2 for row in points.rows)
    idx = ResultStore(path).index().query("study == 'my_grid'")
    header = next(h for h, metric in points.sources.items() if metric == "metrics.torque_norm_l2")
    assert header.startswith("torque norm (L2) [0, 0.3] s [N m s^1/2]")  # the metric's window in its header
    for row in points.rows:
        lam0, lam1 = (float(row[c]) for c in ("controller.lambda_0 [1/s^2 m^(1-alpha1)]",
                                               "controller.lambda_1 [m^(1-alpha2) s^(alpha2-2)]"))
        mine = (idx["controller.lambda_0"] == lam0) & (idx["controller.lambda_1"] == lam1)
        values = idx[mine]["metrics.torque_norm_l2"]
        iv = row[header]
        low, high = sps.t.interval(0.95, len(values) - 1, loc=values.mean(), scale=sps.sem(values))
        assert len(values) == iv.n == 2 and iv.estimate == pytest.approx(values.mean())
        assert (iv.low, iv.high) == pytest.approx((low, high)) and low < high
    images = {img for b in report.blocks if isinstance(b, Figure) for img in b.images}
    assert images == {f"study_my_grid_{part}.png" for part in ("controller_lambda_0", "controller_lambda_1", "heatmap",
                                                               "timeseries", "report0")}
    for img in images:
        assert (tmp_path / "out" / "figures" / img).is_file()
    page = (tmp_path / "out" / "index.md").read_text(encoding="utf-8")
    assert "## " in page and not re.search(r"\bnan\b", page, re.IGNORECASE)  # no NaN metric anywhere


def test_a_parameter_that_does_not_apply_to_a_row_prints_a_dash_not_nan():
    # a TSM row has no controller.K_p, a set point no trajectory.center: NaN in the index, "-" in the table
    idx = complete_index(pd.DataFrame({
        "run_id": ["a" * 16, "b" * 16, "c" * 16], "study": "s", "case": ["tsm", "osc", "osc"], "status": "ok",
        "label": ["(3.12)-(3.13)", "osc", "osc"], "controller.kind": ["tsm", "osc", "osc"],
        "controller.K_p": [np.nan, 3e4, 1e5], "trajectory.kind": ["circle", "circle", "set_point"],
        "trajectory.center[0]": [0.5, 0.5, np.nan], "trajectory.center[1]": [0.25, 0.25, np.nan]}))
    table = metrics_table(idx, "runs")
    assert [row["controller.K_p [1/s^2]"] for row in table.rows] == ["-", "30000", "100000"]
    assert [row["trajectory.center [m]"] for row in table.rows] == ["(0.5, 0.25)", "(0.5, 0.25)", "-"]
    assert not re.search(r"\bnan\b", render_markdown([table]), re.IGNORECASE)


# --- figures as jobs ----------------------------------------------------------------------------


def draw_line(y: np.ndarray, title: str):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot(y)
    ax.set_title(title)
    return fig


def test_unchanged_figures_are_taken_from_the_published_folder_and_changed_ones_drawn(tmp_path):
    published, stage = tmp_path / "figures", tmp_path / "stage"
    jobs = [FigureJob("a", draw_line, (np.arange(3.0), "a")), FigureJob("b", draw_line, (np.ones(3), "b"))]
    first = render(jobs, published, processes=1)
    assert sorted(first.drawn) == ["a", "b"] and first.skipped == []
    changed = [jobs[0], FigureJob("b", draw_line, (np.ones(3), "b, changed"))]
    again = render(changed, stage, processes=1, previous=published)
    assert again.drawn == ["b"] and again.skipped == ["a"]
    assert (stage / "a.png").stat().st_ino == (published / "a.png").stat().st_ino  # linked, not drawn
    assert (stage / "b.png").read_bytes() != (published / "b.png").read_bytes()
    pdf = render(changed, tmp_path / "pdf", pdf=True, processes=1, previous=stage)
    assert sorted(pdf.drawn) == ["a", "b"]  # no PDF there yet: drawn
    assert (tmp_path / "pdf" / "a.pdf").is_file()


def test_figures_are_drawn_while_the_sections_go_on_from_the_inputs_they_were_asked_with(tmp_path):
    """A figure asked for is drawn before the report is finished (the drawing overlaps the sections), and from
    its inputs as they were when it was asked for: a section that changes an array afterwards changes nothing."""
    import time

    from tsm_pipeline.report.render import Drawing

    y = np.arange(5.0)
    with Drawing(tmp_path / "overlap", processes=2) as drawing:
        drawing.submit(FigureJob("a", draw_line, (y, "a")))
        y[:] = -1.0  # after the figure was asked for
        deadline = time.monotonic() + 60
        while not (tmp_path / "overlap" / "a.png").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert (tmp_path / "overlap" / "a.png").exists(), "not drawn before finish"
        stats = drawing.finish()
    assert stats.drawn == ["a"] and stats.processes == 2
    render([FigureJob("a", draw_line, (np.arange(5.0), "a"))], tmp_path / "oracle", processes=1)
    assert (tmp_path / "overlap" / "a.png").read_bytes() == (tmp_path / "oracle" / "a.png").read_bytes()


_KILLED_REPORT = """
import os, sys, time
from pathlib import Path
from tsm_pipeline.report.render import FigureJob, render

def slow(stem):
    os.write(1, f"{os.getpid()}\\n".encode())  # one write: the two processes' lines cannot interleave (print's can)
    time.sleep(600)  # then outlast any test

render([FigureJob(stem, slow, (stem,)) for stem in "abcd"], Path(sys.argv[1]), processes=2)
"""


def _alive(pid: int) -> bool:
    import os

    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as f:  # a zombie has exited
        return f.read().split(") ")[-1][0] != "Z"


def test_no_drawing_process_outlives_a_report_killed_with_sigkill(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    proc = subprocess.Popen([sys.executable, "-c", _KILLED_REPORT, str(tmp_path)], stdout=subprocess.PIPE, text=True)
    pids = []
    try:
        while len(pids) < 2:  # both drawing processes are drawing (a fresh home may print other lines first)
            line = proc.stdout.readline()
            if not line:
                break
            if line.strip().isdigit():
                pids.append(int(line))
        assert len(pids) == 2, "the report ended before both drawing processes started"
        os.kill(proc.pid, signal.SIGKILL)  # no clean-up runs in the report's process
        proc.wait()
        deadline = time.monotonic() + 30
        while any(_alive(p) for p in pids) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not any(_alive(p) for p in pids)
    finally:
        for pid in [proc.pid, *pids]:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)


# --- the shipped examples -----------------------------------------------------------------------


def test_the_example_studies_validate_and_vary_what_they_say():
    specs = {p.stem: load_study(p) for p in sorted(EXAMPLES.glob("*.yaml"))}
    assert set(specs) == {"gain_grid", "noise_replicates", "horizons", "x_hat", "monte_carlo_metrics"}
    runs = {name: s.expand() for name, s in specs.items()}
    assert len(runs["gain_grid"]) == 9 and len(specs["gain_grid"].grid) == 2
    seeds = {r.config.simulation.seed for r in runs["noise_replicates"]}
    assert len(runs["noise_replicates"]) == 16 and len(seeds) == 8
    assert sorted({r.config.simulation.t_final for r in runs["horizons"]}) == [4.0, 12.0]
    assert all(r.config.evaluation.torque_window[1] == r.config.simulation.t_final for r in runs["horizons"])
    assert len({r.config.uncertainty.X_hat for r in runs["x_hat"]}) == 3
    mc = runs["monte_carlo_metrics"]
    assert len(mc) == 16 and len({r.config.uncertainty.X_hat for r in mc}) == 8
    assert all(r.config.recording.stored_series() == () and not r.config.recording.diagnostics for r in mc)
    frame = pd.DataFrame([r.params for r in runs["gain_grid"]])
    assert frame.drop_duplicates().shape == (9, 2)


def test_a_zip_whose_fields_are_not_one_to_one_is_described_as_one_zip():
    """A zip of scenarios (two circles that differ in omega only, a set point without radius or omega) is split
    into several axes by the structure, which reads columns one by one; the description names the zip of the
    spec and its number of points instead of listing those axes."""
    from tsm_pipeline.report.structure import infer_structure
    from tsm_pipeline.report.studies import describe

    nan = float("nan")
    df = pd.DataFrame({"case": ["a"] * 3 + ["b"] * 3, "status": "ok",
                       "trajectory.kind": ["circle", "circle", "setpoint"] * 2,
                       "trajectory.radius": [0.15, 0.15, nan] * 2, "trajectory.omega": [1.0, 2.0, nan] * 2,
                       "trajectory.point[0]": [nan, nan, 0.55] * 2, "trajectory.point[1]": [nan, nan, 0.4] * 2})
    spec = {"zip": [{"trajectory": [{"kind": "circle"}, {"kind": "circle", "omega": 2.0},
                                    {"kind": "setpoint", "point": [0.55, 0.4]}]}]}
    st = infer_structure(df, spec)
    assert len(st.axes) > 1  # what the structure makes of it
    text = describe("s", df, st, spec)
    assert "a zip of 3 points over `trajectory`" in text and "axis `trajectory" not in text
    assert "axis `trajectory" in describe("s", df, st, None)  # without the spec: the axes, as read
