"""The falsification search (issue 23): robustness values with their sign, the search: block and its admissible
set, the optimisers, every evaluation an ordinary stored run, and a search resumed after kill -9."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from pydantic import ValidationError

from tsm_pipeline.config.identity import run_id
from tsm_pipeline.pipeline.robustness import NO_SCORE, WORST_SCORE, Objective, rho
from tsm_pipeline.pipeline.search import OPTIMIZERS, box, drive, optimiser
from tsm_pipeline.pipeline.study import Study, StudyError, load_study
from tsm_pipeline.sim.metrics import METRICS, run_metrics
from tsm_pipeline.store import ResultStore

ROOT = Path(__file__).resolve().parents[1]
X_BOUNDS = {"uniform": ["uncertainty.X_lower", "uncertainty.X_upper"]}
# The block of issue 23, as it is written there.
ISSUE_BLOCK = """
search:
  optimizer: de                 # random | de | cmaes
  budget: 300                   # evaluations per seed
  seeds: [1, 2, 3, 4, 5]
  objective: {metric: metrics.max_abs_ee, sense: max}   # or a named robustness value
  fields:
    uncertainty.X_hat: {uniform: [uncertainty.X_lower, uncertainty.X_upper]}
    uncertainty.friction.d2: {uniform: [0.0, 7.0]}
"""


# --- robustness values: hand-computed on a synthetic trace -----------------------------------------------------


def synthetic_trace():
    """t in [0, 9] s by 0.5 s; e^e = 0.5 m at t = 2 (outside [5, 9]), 4e-4 m at t = 6 (element 2), 1e-4 m
    elsewhere; ||v|| peaks at 250 N m; the total variation of v grows by 10 N m per second."""
    t = np.arange(0.0, 9.01, 0.5)
    e = np.zeros((t.size, 3))
    e[:, :2] = 1e-4
    e[t == 2.0, 0] = 0.5
    e[t == 6.0, 1] = -4e-4
    v_peak = np.full(t.size, 3.0)
    v_peak[5] = 250.0
    cum = np.zeros((t.size, 3))
    cum[:, 2] = 10.0 * t
    return run_metrics(t, e, np.zeros(t.size), v_peak, cum)


def test_rho_track_is_the_tolerance_minus_the_largest_tracking_error_in_the_window():
    m = synthetic_trace()
    assert rho("rho_track", m) == pytest.approx(1e-3 - 4e-4, abs=1e-15)  # the 0.5 m at t = 2 s is outside [5, 9]
    assert rho("rho_track", m, bound=2e-4) == pytest.approx(2e-4 - 4e-4, abs=1e-15)


def test_rho_torque_and_the_chattering_margin_against_their_hand_computed_values():
    m = synthetic_trace()
    assert rho("rho_torque", m, bound=200.0) == pytest.approx(200.0 - 250.0)
    assert rho("rho_torque", m, bound=300.0) == pytest.approx(50.0)
    assert rho("rho_chattering", m, bound=12.0) == pytest.approx(12.0 - 10.0)  # (10 N m/s x 4 s) / 4 s


def test_sign_convention_a_negative_rho_falsifies_the_claim_and_a_diverged_run_falsifies_every_claim():
    m = synthetic_trace()
    for name, bound in (("rho_track", 1e-3), ("rho_torque", 200.0), ("rho_chattering", 12.0)):
        holds = {"rho_track": m["max_abs_ee"] <= bound, "rho_torque": m["peak_torque"] <= bound,
                 "rho_chattering": m["chattering_index"] <= bound}[name]
        assert (rho(name, m, bound) >= 0) == holds
        assert rho(name, m, bound, status="diverged") == -math.inf
        assert math.isnan(rho(name, {}, bound, status="failed"))


def test_an_objective_scores_what_the_optimiser_minimises():
    m = synthetic_trace()
    track = Objective(robustness="rho_track")
    assert track.falsifies and track.score(m) == track.value(m) == pytest.approx(6e-4)
    worst_error = Objective(metric="metrics.max_abs_ee", sense="max")
    assert not worst_error.falsifies
    assert worst_error.value(m) == pytest.approx(4e-4) and worst_error.score(m) == pytest.approx(-4e-4)
    assert Objective(metric="metrics.peak_torque", sense="min").score(m) == pytest.approx(250.0)
    assert track.score(m, "diverged") == WORST_SCORE and track.score({}, "failed") == NO_SCORE


@pytest.mark.parametrize("given, says", [
    ({"robustness": "rho_torque"}, "give its limit as bound (in N m)"),
    ({"metric": "metrics.max_abs_ee"}, "sense: max"),
    ({"metric": "metrics.nope", "sense": "max"}, "is not a stored metric"),
    ({"robustness": "rho_track", "sense": "min"}, "always minimised"),
    ({"robustness": "rho_track", "metric": "metrics.max_abs_ee", "sense": "max"}, "give either"),
    ({"robustness": "rho_track", "limit": 1.0}, "Extra inputs are not permitted"),
])
def test_a_bad_objective_is_refused_with_the_fix(given, says):
    with pytest.raises(ValidationError, match=says.replace("(", r"\(").replace(")", r"\)")):
        Objective(**given)


# --- the search: block -------------------------------------------------------------------------------------------


def search_study(tmp_path: Path, block: str, cases: str = "", name: str = "ws") -> Study:
    path = tmp_path / f"{name}.yaml"
    path.write_text(f"schema_version: 1\nname: {name}\n{cases}{block}", encoding="utf-8")
    return load_study(path)


def test_the_block_of_the_issue_validates_and_expands_into_the_nominal_run(tmp_path):
    study = search_study(tmp_path, ISSUE_BLOCK)
    assert study.search.optimizers == ("de", "random") and study.search.budget == 300
    (nominal,) = study.expand()
    assert nominal.replicate == 0 and nominal.run_id == run_id(Study(name="plain").expand()[0].config)


@pytest.mark.parametrize("field, rng, says", [
    ("uncertainty.X_hat", "{uniform: [0.2, 0.5]}",
     r"search.fields.uncertainty.X_hat: .*\[X_lower, X_upper\] of \(2.6\)"),
    ("uncertainty.friction.d2", "{uniform: [0.0, 8.0]}",
     r"search.fields.uncertainty.friction.d2: .*above uncertainty.bounds.friction.d2_upper = 7.*Theorem 1"),
    ("uncertainty.friction.d4", "{uniform: [-0.1, 0.2]}", r"uncertainty.friction.d4: .*admissible range"),
    ("controller.epsilon", "{uniform: [0.0, 0.1]}", r"search.fields.controller.epsilon: .*> 0"),
])
def test_a_range_outside_the_admissible_set_names_the_field_and_the_rule(tmp_path, field, rng, says):
    block = ISSUE_BLOCK.replace("uncertainty.friction.d2: {uniform: [0.0, 7.0]}", f"{field}: {rng}")
    if field == "uncertainty.X_hat":
        block = block.replace("uncertainty.X_hat: {uniform: [uncertainty.X_lower, uncertainty.X_upper]}\n", "")
    with pytest.raises(StudyError, match=says):
        search_study(tmp_path, block).expand()


@pytest.mark.parametrize("change, says", [
    (("optimizer: de", "optimizer: nelder"), "optimizer"),
    (("budget: 300", "budget: 305"), "not a whole number of generations .* make it 300"),
    (("seeds: [1, 2, 3, 4, 5]", "seeds: [1, 1]"), "distinct seeds"),
    (("budget: 300", "budget: 300\n  population: 4"), "differential evolution needs at least 5"),
    (("{uniform: [0.0, 7.0]}", "{normal: [5.0, 0.5]}"), "needs a bounded range"),
    (("uncertainty.friction.d2:", "uncertainty.friction.d9:"), "does not exist in RunConfig"),
    (("budget: 300", "budget: 300\n  generations: 3"), "Extra inputs are not permitted"),
])
def test_a_bad_search_block_is_refused_naming_the_field(tmp_path, change, says):
    with pytest.raises(StudyError, match=says):
        search_study(tmp_path, ISSUE_BLOCK.replace(*change))


def test_a_search_has_cases_only(tmp_path):
    with pytest.raises(StudyError, match="search: and grid: do not combine"):
        search_study(tmp_path, ISSUE_BLOCK, cases="grid: {controller.epsilon: [0.1, 0.2]}\n")


def test_a_decision_maps_to_the_ends_of_each_range_and_keeps_the_nominal_elsewhere(tmp_path):
    block = ISSUE_BLOCK.replace("uncertainty.friction.d2: {uniform: [0.0, 7.0]}", "uncertainty.Y_hat: {relative: 0.2}")
    study = search_study(tmp_path, block)
    bx = box(study.search, study.expand()[0].config.model_dump(mode="json"))
    assert bx.dim == 3 + 11
    np.testing.assert_allclose(bx.lo[:3], [0.3, 0.25, 0.25])
    np.testing.assert_allclose(bx.hi[:3], [0.55, 0.45, 0.4])
    true_y = np.array([7.7, 2.4, 0.4, 2.6, 1.3, 1.2, 128.0, 64.0, 16.0, 2.0, 2.0])
    np.testing.assert_allclose(bx.lo[3:], 0.8 * true_y)
    np.testing.assert_allclose(bx.hi[3:], 1.2 * true_y)
    mid = bx.values(np.full(bx.dim, 0.5))
    np.testing.assert_allclose(mid["uncertainty.X_hat"], [0.425, 0.35, 0.325])
    np.testing.assert_allclose(mid["uncertainty.Y_hat"], true_y)


# --- the optimisers ----------------------------------------------------------------------------------------------


def sphere(rows: np.ndarray) -> np.ndarray:
    return ((rows - 0.3) ** 2).sum(axis=1)


def run_alone(name: str, seed: int, dim: int = 8, budget: int = 200, population: int = 10) -> list[float]:
    scores: list[float] = []

    def evaluate(pending):
        out = {key: sphere(rows) for key, rows in pending.items()}
        for rows in pending.values():
            assert rows.shape[1] == dim and (rows >= 0).all() and (rows <= 1).all()
        scores.extend(out["x"])
        return out

    drive({"x": optimiser(name, dim, budget, population, seed)}, evaluate)
    return scores


@pytest.mark.parametrize("name", OPTIMIZERS)
def test_each_optimiser_spends_its_budget_exactly_and_replays_the_same_evaluations(name):
    first = run_alone(name, seed=3)
    assert len(first) == 200
    assert run_alone(name, seed=3) == first
    assert run_alone(name, seed=4) != first


def test_de_and_cmaes_beat_random_search_on_a_sphere_at_the_same_budget():
    """The optimisers' wiring: a smooth bowl in 8 dimensions, 200 evaluations, 10 seeds."""
    for name in ("de", "cmaes"):
        wins = sum(min(run_alone(name, s)) < min(run_alone("random", s)) for s in range(10))
        assert wins >= 8, name


def test_searches_driven_together_see_only_their_own_scores():
    alone = run_alone("de", seed=5)
    seen = []

    def evaluate(pending):
        out = {key: sphere(rows) + (0 if key == "de" else 100) for key, rows in pending.items()}
        seen.extend(out.get("de", []))
        return out

    drive({"de": optimiser("de", 8, 200, 10, 5), "cma": optimiser("cmaes", 8, 200, 10, 5),
           "rnd": optimiser("random", 8, 200, 10, 5)}, evaluate)
    assert seen == alone


# --- evaluations are stored runs; a resumed search ----------------------------------------------------------------

SHORT = {"simulation": {"t_final": 0.05}, "recording": {"diagnostics": False},
         "evaluation": {"torque_window": [0, 0.05], "error_window": [0.0, 0.05]}}


def write_spec(tmp_path: Path, budget: int = 10, seeds=(1,)) -> Path:
    spec = {"schema_version": 1, "name": "ws_tiny", "base": SHORT,
            "cases": {"eq3.13-3.23": {"controller": {"kind": "tsm", "switching": "boundary_layer"}}},
            "search": {"optimizer": "de", "budget": budget, "population": 5, "seeds": list(seeds),
                       "objective": {"robustness": "rho_track"},
                       "fields": {"uncertainty.X_hat": X_BOUNDS, "uncertainty.friction.d2": {"uniform": [0.0, 7.0]}}}}
    path = tmp_path / "ws_tiny.yaml"
    path.write_text(yaml.safe_dump(spec), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def searched(tmp_path_factory):
    """A tiny search (one controller, de and random, 10 evaluations each, 0.05 s runs) run once into a store."""
    from tsm_pipeline.pipeline.search_runs import run_search

    tmp_path = tmp_path_factory.mktemp("search")
    study = load_study(write_spec(tmp_path))
    return study, tmp_path, run_search(study, tmp_path / "s.h5", jobs=2, floor=False, quiet=True)


def test_every_evaluation_is_a_stored_run_and_a_second_search_replays_the_store(searched):
    from tsm_pipeline.pipeline.search_runs import run_search

    study, tmp_path, first = searched
    assert first.evaluations == 20 and first.ran == 21  # de and random, 10 each, and the nominal run
    store = ResultStore(tmp_path / "s.h5")
    index = store.index(study="ws_tiny")
    assert sorted(index["replicate"]) == list(range(21))
    for tr in first.traces:
        for k, rid in enumerate(tr.run_ids):
            assert run_id(store.config(rid)) == rid
            assert study.search.decode(study.search.replicate(tr.slot, k)) == (tr.optimizer, tr.seed, k)
            row = index[index["run_id"] == rid].iloc[0]
            assert tr.scores[k] == 1e-3 - row["metrics.max_abs_ee"]
    again = run_search(study, tmp_path / "s.h5", jobs=2, floor=False, quiet=True)
    assert again.ran == 0
    assert [t.run_ids for t in again.traces] == [t.run_ids for t in first.traces]
    assert [t.scores for t in again.traces] == [t.scores for t in first.traces]


def test_the_report_shows_each_optimisers_best_so_far_the_worst_case_and_the_ledger(searched):
    from tsm_pipeline.report.build import build

    study, tmp_path, result = searched
    report = build(tmp_path / "s.h5", tmp_path / "report", studies=["ws_tiny"], processes=1)
    worst_trace, k = result.worst()
    best = worst_trace.scores[k]
    (row,) = report.table("search_worst_ws_tiny").rows
    assert row["value"] == f"{best:.4g}" and row["run"] == f"`{worst_trace.run_ids[k]}`"
    assert row["found by"] == f"{worst_trace.optimizer}, seed 1, evaluation {k + 1}"
    compare = {r["optimizer"]: r for r in report.table("search_compare_ws_tiny").rows}
    for tr in result.traces:
        assert compare[tr.optimizer]["final best, median"] == f"{min(tr.scores):.4g}"
    de_lower = min(result.traces[0].scores) < min(result.traces[1].scores)
    assert compare["de"]["lower than random"] == f"{int(de_lower)} of 1 seeds"
    (ledger,) = report.table("search_ledger_ws_tiny").rows
    falsified = best < 0  # 0.05 s is far too short to reach 1e-3 m: every run falsifies the claim
    assert falsified and ledger["search"].startswith("falsified by search at X_hat = [")
    assert f"(rho = {best:.4g} m" in ledger["search"]
    for stem in ("study_ws_tiny_best_so_far", "study_ws_tiny_worst_series"):
        assert (tmp_path / "report" / "figures" / f"{stem}.png").stat().st_size > 10_000


def test_tsm_run_case_worst_replays_the_worst_evaluation_bit_for_bit(searched, capsys):
    from tsm_pipeline.cli import main

    study, tmp_path, result = searched
    spec = str(tmp_path / "ws_tiny.yaml")
    assert main(["run", spec, "--store", str(tmp_path / "s.h5"), "--no-floor", "--case", "worst"]) == 0
    out = capsys.readouterr().out
    tr, k = result.worst()
    assert f"worst case {tr.run_ids[k]}" in out and "identical to the store, bit for bit" in out
    assert out.count("replayed") == len(METRICS) + 1  # a line per metric (no floor metrics here), then the verdict


def test_case_worst_and_force_say_what_a_search_needs(searched, tmp_path, capsys):
    from tsm_pipeline.cli import main

    study, folder, _ = searched
    plain = tmp_path / "plain.yaml"
    plain.write_text("schema_version: 1\nname: plain\n", encoding="utf-8")
    assert main(["run", str(plain), "--store", str(tmp_path / "x.h5"), "--case", "worst"]) == 2
    assert "no study among plain has a search: block" in " ".join(capsys.readouterr().err.split())
    assert main(["run", str(folder / "ws_tiny.yaml"), "--store", str(tmp_path / "x.h5"), "--force"]) == 2
    assert "--force does not apply to a search" in " ".join(capsys.readouterr().err.split())


@pytest.mark.slow
def test_a_search_on_a_dask_cluster_makes_the_same_evaluations_as_on_the_local_workers(searched):
    distributed = pytest.importorskip("distributed")
    from tsm_pipeline.pipeline.search_runs import run_search

    study, tmp_path, local = searched
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        remote = run_search(study, tmp_path / "dask.h5", executor="dask", scheduler=cluster.scheduler_address,
                            floor=False, quiet=True)
    assert remote.ran == 21
    assert [t.run_ids for t in remote.traces] == [t.run_ids for t in local.traces]
    assert [t.scores for t in remote.traces] == [t.scores for t in local.traces]


def test_a_search_on_dask_needs_a_scheduler(searched):
    from tsm_pipeline.pipeline.runner import RunnerError
    from tsm_pipeline.pipeline.search_runs import run_search

    study, tmp_path, _ = searched
    with pytest.raises(RunnerError, match="dask with a scheduler address"):
        run_search(study, tmp_path / "none.h5", executor="dask")


def tsm(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "tsm_pipeline.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


@pytest.mark.slow
def test_a_search_killed_partway_and_resumed_reaches_the_same_best_as_an_uninterrupted_one(tmp_path):
    spec = str(write_spec(tmp_path, budget=20))
    whole = tsm("run", spec, "--store", str(tmp_path / "whole.h5"), "--no-floor")
    out, err = whole.communicate(timeout=300)
    assert whole.returncode == 0, err
    killed = tsm("run", spec, "--store", str(tmp_path / "cut.h5"), "--no-floor", start_new_session=True)
    deadline = time.monotonic() + 300
    store = ResultStore(tmp_path / "cut.h5")
    while time.monotonic() < deadline and not (store.exists() and 10 <= len(store.statuses())):
        time.sleep(0.05)
    os.killpg(killed.pid, signal.SIGKILL)
    killed.communicate()
    assert 10 <= len(store.statuses()) < 41, "the kill came too late to cut the search"
    resumed = tsm("run", spec, "--store", str(tmp_path / "cut.h5"), "--no-floor")
    out, err = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, err
    a = ResultStore(tmp_path / "whole.h5").index(study="ws_tiny").sort_values("replicate")
    b = store.index(study="ws_tiny").sort_values("replicate")
    assert list(a["run_id"]) == list(b["run_id"])
    np.testing.assert_array_equal(a["metrics.max_abs_ee"], b["metrics.max_abs_ee"])
    replay = tsm("run", spec, "--store", str(tmp_path / "cut.h5"), "--no-floor", "--case", "worst")
    out, err = replay.communicate(timeout=300)
    assert replay.returncode == 0 and "identical to the store, bit for bit" in out, out + err
    best = a.loc[a["replicate"] > 0, "metrics.max_abs_ee"].max()
    assert f"{1e-3 - best:.6g}" in out
