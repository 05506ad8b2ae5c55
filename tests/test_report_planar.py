"""The planar-arms section (report.planar): n, r and the core read from the index, the cores compared, findings."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from tsm_pipeline.report.planar import US, _cores, _rows, arm_columns, findings


def index(rows: list[dict]) -> pd.DataFrame:
    base = {"status": "ok", "steps": 1000, "metrics.max_abs_ee": 1e-5, "metrics.max_abs_ea": 1e-5,
            "metrics.torque_norm_l2": 40.0, "metrics.chattering_index": 2e3, "metrics.peak_torque": 1e3,
            "evaluation.error_window[0]": 5.0, "evaluation.error_window[1]": 9.0,
            "evaluation.torque_window[0]": 1.0, "evaluation.torque_window[1]": 9.0}
    return pd.DataFrame([{**base, **r} for r in rows])


def planar_row(n: int, **more) -> dict:
    return {"robot.kind": "planar", **{f"robot.links[{i}].length": 0.2 for i in range(n)}, **more}


FRAME = index([
    {"robot.kind": "paper", "label": "(3.13),(3.23)", "sim_wall_time": 0.002},
    {**planar_row(3), "label": "(3.13),(3.23)", "sim_wall_time": 0.004, "metrics.torque_norm_l2": 40.4},
    {**planar_row(5), "label": "(3.13),(3.23)", "sim_wall_time": 0.010, "metrics.max_abs_ee": 2e-3},
])


def test_n_r_the_core_and_the_cost_per_step_come_from_the_index():
    df = arm_columns(FRAME)
    assert df["n"].tolist() == [3, 3, 5] and df["r"].tolist() == [1, 1, 3]
    assert df["core"].tolist() == ["closed form", "generic", "generic"]
    assert df[US].tolist() == pytest.approx([2.0, 4.0, 10.0])  # 1e6 * wall / steps [us]


def test_the_generic_3r_is_compared_with_the_closed_form_metric_by_metric():
    (row,) = _cores(arm_columns(FRAME))
    torque = next(k for k in row if k.startswith("torque norm (L2)"))
    assert row[torque] == pytest.approx(0.01) and row["cost per step, generic / closed form"] == pytest.approx(2.0)
    assert all(v == 0.0 for k, v in row.items() if k.startswith("max |e^e|"))


def test_the_rows_and_findings_say_what_the_runs_say():
    df = arm_columns(FRAME)
    assert [(r["n"], r["core"]) for r in _rows(df)] == [(3, "closed form"), (3, "generic"), (5, "generic")]
    text = " ".join(findings(df))
    assert "2 of 3 runs track within 1e-3 m" in text and "n = 5: 0 of 1" in text
    assert "(3.13),(3.23) to 1.0e-02" in text and "2.00x to 2.00x the closed form's" in text
    assert "from 4.00 us at n = 3 to 10.00 us at n = 5 (2.50x)" in text
    assert not math.isnan(_rows(df)[0][US])


def test_no_two_controllers_share_a_colour_in_the_figure():
    from tsm_pipeline.report.catalog import controller_color
    from tsm_pipeline.report.planar import distinct_colors

    labels = ["(3.25)-(3.26) with (3.23)", "(3.13),(3.23)", "osc", "jt_pd"]
    colors = distinct_colors(labels)
    assert len(set(colors.values())) == len(labels)
    assert colors["(3.13),(3.23)"] == controller_color("(3.13),(3.23)")  # the catalog's where it is free


def test_each_planar_arm_gets_its_floors_only_when_asked():
    """The least-torque floors of each planar arm (report.floors.arm_floors_blocks): one setting per arm, not the
    closed-form 3R (the paper's section has it); without ``--compute-floors`` a sentence says how to get them."""
    from types import SimpleNamespace

    from tsm_pipeline.config.schemas import RunConfig
    from tsm_pipeline.report.doc import Para
    from tsm_pipeline.report.floors import arm_floors_blocks, settings

    df = pd.concat([FRAME, index([{**planar_row(5), "label": "osc", "sim_wall_time": 0.01}])], ignore_index=True)
    df = df.assign(run_id=["paper", "3r", "5r", "5r-osc"], study="planar_arms")
    assert [r["run_id"] for r in settings(df)] == ["3r", "5r"]
    link = {"length": 0.2, "mass": 1.0, "com": 0.1, "inertia": 0.01}
    source = SimpleNamespace(cache_dir=None, config=lambda rid: RunConfig.model_validate(
        {"robot": {"kind": "planar", "links": [link] * {"3r": 3, "5r": 5}[rid]}}))
    ctx = SimpleNamespace(study=lambda name: df, source=source, compute_floors=False)
    (para,) = arm_floors_blocks(ctx, "planar_arms")
    assert isinstance(para, Para) and "the planar 3R, the planar 5R are not computed" in para.text
    assert "--compute-floors" in para.text


def test_an_arms_floors_table_has_its_three_sets_and_the_a_optimal_tracker_over_each():
    from types import SimpleNamespace

    from tsm_pipeline.config.schemas import RunConfig
    from tsm_pipeline.report import floors

    cfg = RunConfig.model_validate({"robot": {"kind": "planar", "links": [
        {"length": 0.2, "mass": 1.0, "com": 0.1, "inertia": 0.01}] * 4}})
    value = {"kinematics": 10.0, "range": 11.0, "speed": 12.0}
    records = tuple({"set": k, "reading": r, "cpu_seconds": 1.5, "check": {r: v * (3 if r == "integral" else 1),
                                                                          "inside": True, "task_error": 1e-4}}
                    for k, v in value.items() for r in ("l2", "integral"))
    fl = floors.Floors("k", records, "a test", {})
    ref = pd.Series({"run_id": "4r", "metrics.floor_torque_norm_l2": 15.0, "metrics.floor_torque_norm_integral": 45.0})
    ctx = SimpleNamespace(runs=pd.DataFrame(columns=["run_id", "status", "metrics.max_abs_ee"]))
    table = floors._arm_floors_table(ctx, cfg, ref, fl, "the planar 4R")
    assert [r["constraint set"] for r in table.rows] == ["(a) kinematics only", "(c) joint range",
                                                         "(d) joint-speed limit"]
    assert [r["A-optimal / floor (L2)"] for r in table.rows] == pytest.approx([1.5, 15 / 11, 1.25])
    assert [r["CPU of the search [s]"] for r in table.rows] == [3.0] * 3
    assert all(r["tracking runs whose tightest set it is"] == 0 for r in table.rows)
