"""The tuning rule of the task-space baselines (report/tuning.py) and the shipped tuning grids (issue 11)."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tsm_pipeline import simulate
from tsm_pipeline.paper import TRACKING_TOLERANCE
from tsm_pipeline.pipeline.study import load_study
from tsm_pipeline.report.tuning import GRIDS, select_gains

GAINS = ("controller.K_p", "controller.K_d")
ROOT = Path(__file__).resolve().parents[1]
SHIPPED = [g for g in GRIDS if g.ships_defaults]
SELECTING = [g for g in GRIDS if g.ships_defaults or g.used_by]  # grids whose selection some study must run
PANDA = [g for g in GRIDS if g.used_by and g.used_by[0] == "panda"]  # in the Panda study's setting, not the paper's


def _spec(study: str) -> Path:
    path = ROOT / "experiments" / f"{study}.yaml"
    return path if path.exists() else ROOT / "benchmarks" / f"{study}.yaml"


def _target_gains(grid) -> dict[str, float]:
    """The gains the grid must select: the schema's defaults, or those of the case ``grid.used_by`` runs."""
    if grid.used_by is None:
        controller = grid.controller()
    else:
        study, case = grid.used_by
        controller = next(r.config.controller for r in load_study(_spec(study)).expand() if r.case == case)
    return {g: float(getattr(controller, g.split(".")[-1])) for g in grid.gains}


def _grid(rows: list[tuple]) -> pd.DataFrame:
    """(K_p, K_d, status, torque, max |e^e|) rows as a run index."""
    return pd.DataFrame([{"run_id": f"r{i}", "controller.K_p": kp, "controller.K_d": kd, "status": st,
                          "metrics.torque_norm_l2": tq, "metrics.max_abs_ee": ee}
                         for i, (kp, kd, st, tq, ee) in enumerate(rows)])


def test_least_torque_among_the_runs_within_tolerance_wins():
    df = _grid([(1e3, 10, "ok", 150.0, 5e-3),  # least torque, but beyond 1e-3 m
                (1e4, 10, "ok", 170.0, 5e-4),
                (1e4, 30, "ok", 160.0, 9e-4),  # the answer
                (1e5, 30, "ok", 165.0, 1e-5)])
    sel = select_gains(df, GAINS)
    assert sel.gains == {"controller.K_p": 1e4, "controller.K_d": 30.0} and sel.run_id == "r2"
    assert sel.feasible and (sel.n_feasible, sel.n_runs) == (3, 4)
    assert (sel.torque, sel.error) == (160.0, 9e-4)


def test_the_tolerance_is_inclusive_and_ties_go_to_the_smaller_gains():
    df = _grid([(1e5, 10, "ok", 160.0, 1e-4), (1e4, 30, "ok", 160.0, 1e-3), (1e4, 10, "ok", 160.0, 2e-4)])
    assert select_gains(df, GAINS).run_id == "r2"
    assert select_gains(df, GAINS, tolerance=5e-4).run_id == "r2"
    assert select_gains(df, GAINS, tolerance=1.5e-4).run_id == "r0"



def test_a_run_at_exactly_the_tolerance_is_within_it():
    """The paper's "less or equal to 10^-3": the least torque at max |e^e| = 1e-3 m exactly wins, and counts."""
    df = _grid([(1e4, 10, "ok", 150.0, TRACKING_TOLERANCE), (1e4, 30, "ok", 160.0, 1e-4),
                (1e5, 10, "ok", 140.0, 1.001e-3)])
    sel = select_gains(df, GAINS)
    assert (sel.run_id, sel.feasible, sel.n_feasible) == ("r0", True, 2)
    assert select_gains(df, GAINS, tolerance=0.5e-3).run_id == "r1"


@pytest.mark.parametrize("feasible", [True, False])
def test_ties_go_to_the_smaller_first_gain_then_the_smaller_second_in_any_row_order(feasible):
    """Equal torque (or, with no run within tolerance, equal error): the least K_p wins even against a smaller K_d,
    then the least K_d among that K_p. The oracle is Python's order of (K_p, K_d) tuples, on every row order."""
    ee = 5e-4 if feasible else 5e-3
    tied = [(1e4, 300.0), (1e5, 10.0), (1e4, 100.0), (3e4, 30.0)]
    rows = [(kp, kd, "ok", 160.0, ee) for kp, kd in tied] + [(1e3, 10.0, "ok", 170.0, ee * 1.5)]
    best = min(tied)  # (1e4, 100): not (1e5, 10), the least K_d; not (1e4, 300), the first row of K_p = 1e4
    for order in itertools.permutations(range(len(rows))):
        sel = select_gains(_grid([rows[i] for i in order]), GAINS)
        assert (sel.gains["controller.K_p"], sel.gains["controller.K_d"]) == best and sel.feasible == feasible


def test_diverged_and_non_finite_runs_never_win():
    df = _grid([(1e3, 10, "diverged", 1.0, 1e-9), (1e4, 10, "ok", math.nan, 1e-9), (1e4, 30, "ok", 1.0, np.inf),
                (1e5, 30, "ok", 200.0, 1e-4)])
    assert select_gains(df, GAINS).run_id == "r3"


def test_best_reachable_error_when_no_run_meets_the_tolerance():
    df = _grid([(1e3, 10, "ok", 150.0, 5e-3), (1e4, 10, "ok", 180.0, 2e-3), (1e4, 30, "diverged", math.nan, math.nan)])
    sel = select_gains(df, GAINS)
    assert not sel.feasible and sel.n_feasible == 0 and sel.run_id == "r1"


def test_no_finished_run_is_an_error():
    with pytest.raises(ValueError, match="no finished run"):
        select_gains(_grid([(1e3, 10, "diverged", math.nan, math.nan)]), GAINS)


@pytest.mark.parametrize("grid", [g for g in GRIDS if g not in PANDA], ids=lambda g: g.study)
def test_the_tuning_study_varies_exactly_its_two_gains_around_the_defaults(grid):
    """Each grid (experiments/ and the finer benchmarks/ ones) holds the schema's defaults and varies nothing else."""
    runs = load_study(_spec(grid.study)).expand()
    names = [g.split(".")[-1] for g in grid.gains]
    default = grid.controller()
    points = {tuple(getattr(r.config.controller, n) for n in names) for r in runs}
    assert len(points) == len(runs) >= 16
    assert tuple(getattr(default, n) for n in names) in points
    assert all(r.config.controller.model_copy(update={n: getattr(default, n) for n in names}) == default
               for r in runs)


@pytest.mark.slow
@pytest.mark.parametrize("grid", SELECTING, ids=[g.study for g in SELECTING])
def test_the_gains_in_use_are_the_gains_the_shipped_grid_selects(grid):
    """Run the shipped grid (16 runs of 9 s) and apply select_gains: it must return the schema's defaults, or,
    for a grid under a torque limit, the gains of the limited benchmark's case (``used_by``)."""
    rows = []
    for run in load_study(_spec(grid.study)).expand():
        r = simulate(run.config)
        m = r.metrics()
        rows.append({"run_id": run.run_id, "status": r.status, **{g: float(getattr(run.config.controller,
                                                                                      g.split(".")[-1]))
                                                                   for g in grid.gains},
                     "metrics.torque_norm_l2": m["torque_norm_l2"], "metrics.max_abs_ee": m["max_abs_ee"]})
    sel = select_gains(pd.DataFrame(rows), grid.gains)
    assert sel.feasible
    assert sel.gains == _target_gains(grid)


def test_the_torque_map_holds_each_finished_run_marks_the_others_and_stars_the_selection(tmp_path, monkeypatch):
    """The grid figure read back from its matplotlib objects: a cell per gain pair with the run's torque (empty where
    the run did not finish, which says "diverged"), the torque written in the cell, a cross on each finished run
    beyond the tolerance, the star on the selected pair, the gains' units on the axes."""
    from types import SimpleNamespace

    from tsm_pipeline.report import tuning

    saved = []

    def keep(fig, folder, stem):
        saved.append(fig)
        return f"{stem}.png"

    monkeypatch.setattr(tuning, "save", keep)
    df = _grid([(1e3, 10, "diverged", math.nan, math.nan), (1e3, 30, "ok", 150.0, 5e-3), (1e4, 10, "ok", 170.0, 5e-4),
                (1e4, 30, "ok", 160.0, 9e-4), (1e5, 10, "diverged", math.nan, math.nan), (1e5, 30, "ok", 165.0, 2e-3),
                (3e5, 10, "ok", 180.0, TRACKING_TOLERANCE), (3e5, 30, "ok", 175.0, 1e-4)])
    grid = next(g for g in GRIDS if g.study == "tuning_osc")
    ctx = SimpleNamespace(figures=[], fig_dir=tmp_path)
    assert tuning._grid_figure(ctx, df, grid, select_gains(df, GAINS)) == "tuning_osc_grid.png"
    assert ctx.figures == ["tuning_osc_grid"]
    ax = saved[0].axes[0]
    # rows: K_d = 10, 30; columns: K_p = 1e3, 1e4, 1e5, 3e5
    np.testing.assert_array_equal(np.ma.filled(ax.images[0].get_array().astype(float), np.nan),
                                  [[np.nan, 170.0, np.nan, 180.0], [150.0, 160.0, 165.0, 175.0]])
    # cell (row i, column j) is drawn around (j, i), where its text and marks are: K_d grows upwards
    assert list(ax.images[0].get_extent()) == [-0.5, 3.5, -0.5, 1.5] and ax.get_ylim() == (-0.5, 1.5)
    assert sorted((t.get_position(), t.get_text()) for t in ax.texts) == sorted([
        ((0, 0), "diverged"), ((2, 0), "diverged"), ((0, 1.3), "150.0"), ((1, 0.3), "170.0"), ((1, 1.3), "160.0"),
        ((2, 1.3), "165.0"), ((3, 0.3), "180.0"), ((3, 1.3), "175.0")])
    marks = sorted((line.get_marker(), float(line.get_xdata()[0]), float(line.get_ydata()[0])) for line in ax.lines)
    # beyond the tolerance: (1e3, 30) and (1e5, 30), not (3e5, 10) at exactly 1e-3 m; r3 = (1e4, 30) is selected
    assert marks == [("*", 1.0, 1.0), ("x", 0.0, 1.0), ("x", 2.0, 1.0)]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["1000", "10000", "100000", "300000"]
    assert [t.get_text() for t in ax.get_yticklabels()] == ["10", "30"]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("K_p [1/s^2]", "K_d [1/s]")
    assert saved[0].axes[1].get_ylabel() == "L2 torque norm over [1, 9] s [N m s$^{1/2}$]"  # the colour bar
    assert "star = selected" in ax.get_title()


def test_the_report_section_marks_the_selection_of_a_stored_grid(tmp_path):
    """A 2 x 2 osc grid (coarse step) through execute_run, the store and build(): the table flags one selected
    run, the one select_gains picks from the index, and the torque map is written."""
    from tsm_pipeline.config.identity import run_id
    from tsm_pipeline.config.schemas import RunConfig
    from tsm_pipeline.pipeline.runner import execute_run
    from tsm_pipeline.report import build
    from tsm_pipeline.report.data import StoreSource
    from tsm_pipeline.store import ResultStore

    fast = {"dt": 1e-4, "control_period": 1e-4, "record_period": 1e-2}
    members = []
    with ResultStore(tmp_path / "results.h5").writer() as w:
        for kp in (3e3, 3e4):
            for kd in (30.0, 100.0):
                cfg = RunConfig.model_validate({"controller": {"kind": "osc", "K_p": kp, "K_d": kd},
                                                "simulation": fast})
                rid = run_id(cfg)
                w.add(execute_run(rid, cfg.model_dump(mode="json"), floor=False))
                members.append((rid, "base", 0))
        w.set_study_members("tuning_osc", members)
    report = build(tmp_path / "results.h5", tmp_path / "reports", studies=["tuning_osc"])
    assert "failed to build" not in (tmp_path / "reports" / "index.md").read_text()
    table = report.table("tuning_osc_runs")
    chosen = [row for row in table.rows if row["selected"]]
    expected = select_gains(StoreSource(tmp_path / "results.h5").index(), GAINS)
    assert len(table.rows) == 4 and len(chosen) == 1
    assert (chosen[0]["K_p"], chosen[0]["K_d"]) == (expected.gains["controller.K_p"], expected.gains["controller.K_d"])
    assert (tmp_path / "reports" / "figures" / "tuning_osc_grid.png").stat().st_size > 1000


LIMITED = [g for g in GRIDS if g.study.endswith("_limited")]


@pytest.mark.parametrize("grid", PANDA, ids=lambda g: g.study)
def test_the_panda_grids_tune_in_the_panda_studys_setting_on_its_first_path(grid):
    """Fair tuning on the Panda: the grid's runs are the Panda study's runs of its controller on path (a) (the same
    arm, path, time grid, torque limits, sensors and options), at the exact model and with the grid's gains."""
    study, case = grid.used_by
    runs = [r for r in load_study(_spec(study)).expand() if r.case == case]
    first = runs[0].config
    assert first.trajectory.kind == "circle3d"  # path (a), the paper's circle lifted
    gains = [g.split(".")[-1] for g in grid.gains]
    grid_runs = load_study(_spec(grid.study)).expand()
    assert len({tuple(getattr(r.config.controller, g) for g in gains) for r in grid_runs}) == len(grid_runs) >= 16
    for r in grid_runs:
        c = r.config
        assert (c.robot, c.trajectory, c.simulation, c.hardware, c.task) == (
            first.robot, first.trajectory, first.simulation, first.hardware, first.task)
        assert c.controller.model_copy(update={g: getattr(first.controller, g) for g in gains}) == first.controller
        assert c.uncertainty.inertial_error == type(c.uncertainty.inertial_error)(
            **dict.fromkeys(type(c.uncertainty.inertial_error).model_fields, (0.0,) * 7))
    assert grid.controller in {type(first.controller)}


@pytest.mark.parametrize("grid", LIMITED, ids=lambda g: g.study)
def test_a_limited_grid_is_its_unlimited_twin_with_the_torque_limit(grid):
    """Fair tuning under actuators: the same setting as the unlimited grid, the limit of the limited benchmark."""
    from tsm_pipeline.config.schemas import Hardware

    twin = {r.config.model_copy(update={"controller": grid.controller()}) for r in
            load_study(_spec(grid.study.removesuffix("_limited"))).expand()}
    study, _ = grid.used_by
    limit = {r.config.hardware for r in load_study(_spec(study)).expand()}
    runs = load_study(_spec(grid.study)).expand()
    assert len(limit) == 1 and next(iter(limit)).torque_limit is not None
    assert {r.config.hardware for r in runs} == limit
    assert {r.config.model_copy(update={"controller": grid.controller(), "hardware": Hardware()}) for r in runs} == twin


def test_the_limited_benchmark_draws_the_benchmarks_samples():
    """Its scorecard sits beside the benchmark's: the circle's draws are the same, sample by sample."""
    def draws(study):
        return {(r.case, r.replicate): r.config.uncertainty for r in load_study(_spec(study)).expand()
                if r.config.trajectory.kind == "circle" and r.config.robot.dynamics.Y[2] == 0.4}
    free, limited = draws("benchmark"), draws("benchmark_limited")
    assert {k for k in limited if k[0] in {c for c, _ in free}} <= set(free)
    assert all(limited[k] == free[k] for k in limited if k in free) and len(set(limited) & set(free)) == 14
