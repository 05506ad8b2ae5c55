"""The sample: block: draws from the study seed and the sample number, per-field streams, paired draws,
validation that names the field and the distribution, one sample re-run alone, and the Monte Carlo report."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import scipy.stats
from pydantic import ValidationError

from tsm_pipeline.cli import main
from tsm_pipeline.config.identity import run_id
from tsm_pipeline.pipeline.study import Study, StudyError, load_study
from tsm_pipeline.report import montecarlo as mc
from tsm_pipeline.report.catalog import C45, C329
from tsm_pipeline.store import ResultStore

ROOT = Path(__file__).resolve().parents[1]
SHORT = {"simulation": {"t_final": 0.05}, "evaluation": {"torque_window": [0, 0.05], "error_window": [0, 0.05]}}
X_BOUNDS = {"uniform": ["uncertainty.X_lower", "uncertainty.X_upper"]}
LOWER, UPPER = np.array([0.3, 0.25, 0.25]), np.array([0.55, 0.45, 0.4])  # the schema's X_lower, X_upper
TRUE_Y = np.array([7.7, 2.4, 0.4, 2.6, 1.3, 1.2, 128.0, 64.0, 16.0, 2.0, 2.0])  # Y_1..Y_9, d0, d1


def study(fields: dict, n: int = 4, seed: int = 11, **kw) -> Study:
    return Study(name="mc", seed=seed, sample={"n": n, "paired": kw.pop("paired", True), "fields": fields}, **kw)


def oracle_uniforms(seed: int, k: int, path: str, size: int, *stream: int) -> np.ndarray:
    """The documented derivation, written out: SeedSequence([seed, k]) with the sha256 key of the field."""
    key = int.from_bytes(hashlib.sha256(f"tsm-sample-field:{path}".encode()).digest()[:4], "big")
    return np.random.default_rng(np.random.SeedSequence([seed, k], spawn_key=(key, *stream))).random(size)


# --- draws -----------------------------------------------------------------------------------


def test_draws_follow_from_the_seed_and_the_sample_number():
    runs = study({"uncertainty.X_hat": X_BOUNDS}, n=5, seed=11).expand()
    for run in runs:
        u = oracle_uniforms(11, run.replicate, "uncertainty.X_hat", 3)
        assert np.array_equal(run.config.uncertainty.X_hat, LOWER + u * (UPPER - LOWER))
    assert len({run.config.uncertainty.X_hat for run in runs}) == 5
    other = study({"uncertainty.X_hat": X_BOUNDS}, n=5, seed=12).expand()
    assert not {r.config.uncertainty.X_hat for r in runs} & {r.config.uncertainty.X_hat for r in other}


def test_one_sample_expanded_alone_is_that_sample_of_the_whole_study():
    s = study({"uncertainty.X_hat": X_BOUNDS, "uncertainty.friction.d2": {"normal": [5.0, 0.5]}}, n=8,
              cases={"a": {}, "b": {"controller": {"kind": "zergeroglu"}}})
    whole = {(r.case, r.replicate): r for r in s.expand()}
    alone = s.expand(samples=[7])
    assert [(r.case, r.replicate) for r in alone] == [("a", 7), ("b", 7)]
    for r in alone:
        assert r.run_id == whole[(r.case, 7)].run_id == run_id(r.config)
        assert r.config == whole[(r.case, 7)].config
    with pytest.raises(StudyError, match="sample 8 does not exist; its samples are 0 to 7"):
        s.expand(samples=[8])


def test_paired_draws_are_the_same_in_every_case_and_point_and_unpaired_ones_are_not():
    kw = {"cases": {"a": {}, "b": {"controller": {"kind": "zergeroglu"}}}, "grid": {"trajectory.omega": [1.0, 2.0]}}
    paired = study({"uncertainty.X_hat": X_BOUNDS}, **kw).expand()
    by_sample = {}
    for r in paired:
        by_sample.setdefault(r.replicate, set()).add(r.config.uncertainty.X_hat)
    assert all(len(v) == 1 for v in by_sample.values()) and len(by_sample) == 4
    unpaired = study({"uncertainty.X_hat": X_BOUNDS}, paired=False, **kw).expand()
    assert len({r.config.uncertainty.X_hat for r in unpaired}) == len(unpaired) == 16


def test_adding_a_field_leaves_the_other_fields_draws_unchanged():
    one = study({"uncertainty.X_hat": X_BOUNDS}).expand()
    two = study({"uncertainty.friction.d2": {"normal": [5.0, 0.5]}, "uncertainty.X_hat": X_BOUNDS}).expand()
    assert [r.config.uncertainty.X_hat for r in one] == [r.config.uncertainty.X_hat for r in two]
    assert len({r.config.uncertainty.friction.d2 for r in two}) == 4
    assert {r.run_id for r in one}.isdisjoint(r.run_id for r in two)  # the id covers every drawn value


def test_relative_perturbs_the_true_value_of_an_exact_estimate_and_the_configured_value_otherwise():
    runs = study({"uncertainty.Y_hat": {"relative": 0.2}}, n=6).expand()
    for r in runs:
        u = oracle_uniforms(11, r.replicate, "uncertainty.Y_hat", 11)
        assert np.allclose(r.config.uncertainty.Y_hat, TRUE_Y * (0.8 + 0.4 * u), rtol=1e-14)
    nominal = [1.0] * 11
    runs = study({"uncertainty.Y_hat": {"relative": 0.1}}, n=3, base={"uncertainty.Y_hat": nominal}).expand()
    for r in runs:
        u = oracle_uniforms(11, r.replicate, "uncertainty.Y_hat", 11)
        assert np.allclose(r.config.uncertainty.Y_hat, 0.9 + 0.2 * u, rtol=1e-14)


@pytest.mark.parametrize("paired", [True, False])
def test_a_relative_estimate_of_a_drawn_truth_is_within_r_of_the_drawn_value(paired):
    """relative: 0.15 on an exact Y_hat, with the payload Y_9 and the friction d1 drawn in the same block: every
    estimated element lies within 15 % of the truth of its own run, drawn, and the bound is reached (not the 53 %
    of an estimate around the nominal value)."""
    fields = {"uncertainty.Y_hat": {"relative": 0.15}, "robot.dynamics.Y[8]": {"uniform": [8.0, 32.0]},
              "uncertainty.friction.d1": {"uniform": [0.5, 6.0]}}
    runs = study(fields, n=150, paired=paired, cases={"a": {}, "b": {"controller": {"kind": "zergeroglu"}}}).expand()
    error = []
    for r in runs:
        c = r.config
        truth = np.array([*c.robot.dynamics.Y, c.uncertainty.friction.d0, c.uncertainty.friction.d1])
        error.append(np.abs(np.asarray(c.uncertainty.Y_hat) / truth - 1))
    error = np.array(error)
    assert error.max() <= 0.15 * (1 + 1e-12)
    assert (error.max(axis=0) > 0.14).all()  # each element's bound is reached, so the draws are not all at the truth


def test_the_normal_is_truncated_to_the_admissible_range():
    """Inverse CDF of N(mu, sigma) truncated at d2 >= 0, against scipy.stats.truncnorm at the same uniforms."""
    runs = study({"uncertainty.friction.d2": {"normal": [0.2, 1.0]}}, n=40).expand()
    d2 = np.array([r.config.uncertainty.friction.d2 for r in runs])
    u = np.array([oracle_uniforms(11, r.replicate, "uncertainty.friction.d2", 1)[0] for r in runs])
    assert np.allclose(d2, scipy.stats.truncnorm.ppf(u, (0 - 0.2) / 1.0, np.inf, loc=0.2, scale=1.0), atol=1e-12)
    assert d2.min() >= 0
    x_hat = np.array([r.config.uncertainty.X_hat for r in
                      study({"uncertainty.X_hat": {"normal": [0.45, 0.2]}}, n=40).expand()])
    assert (x_hat >= LOWER).all() and (x_hat <= UPPER).all()  # truncated to [X_lower, X_upper] of (2.6)


def test_an_element_and_a_bound_path_are_drawn_element_by_element():
    runs = study({"uncertainty.X_hat[1]": X_BOUNDS}).expand()
    for r in runs:
        u = oracle_uniforms(11, r.replicate, "uncertainty.X_hat[1]", 1)[0]
        assert r.config.uncertainty.X_hat == (0.5, 0.25 + u * 0.2, 0.35)


# --- validation ------------------------------------------------------------------------------


@pytest.mark.parametrize("fields, message", [
    ({"uncertainty.X_hat": {"uniform": [0.2, 0.5]}},
     r"sample.fields.uncertainty.X_hat: uniform \[0.2, 0.5\]: its support \[0.2, 0.5\] in element 0 reaches outside "
     r"the field's admissible range \[X_lower, X_upper\] of \(2.6\)"),
    ({"uncertainty.X_hat": {"relative": 0.5}}, r"sample.fields.uncertainty.X_hat: relative 0.5: its support"),
    ({"uncertainty.friction.d2": {"uniform": [-1.0, 2.0]}},
     r"sample.fields.uncertainty.friction.d2: uniform \[-1.0, 2.0\]: .* admissible range >= 0"),
    ({"uncertainty.X_hat": {"uniform": [0.3, 0.2]}}, r"uniform \[0.3, 0.2\]: lo > hi"),
    ({"uncertainty.friction.d2": {"normal": [5.0, 0.0]}}, r"friction.d2: normal \[5.0, 0.0\]: sigma must be positive"),
    ({"uncertainty.X_hat": {"uniform": [[0.3, 0.3], 0.5]}}, r"has 2 values, the field has 3 elements"),
])
def test_impossible_draws_are_errors_naming_the_field_and_the_distribution(fields, message):
    with pytest.raises(StudyError, match=message):
        study(fields).expand()


@pytest.mark.parametrize("kw, message", [
    ({"fields": {"uncertainty.friction.d2": {"relative": 1.5}}}, "less than 1"),
    ({"fields": {"controller.kind": {"relative": 0.1}}}, "sample.fields.controller.kind: relative 0.1: controller.kind "
                                                          "does not hold numbers"),
    ({"fields": {"uncertainty.X_hatt": X_BOUNDS}}, "sample.fields.uncertainty.X_hatt: uniform .* did you mean|"
                                                   "Did you mean 'X_hat'"),
    ({"fields": {"uncertainty.X_hat": {"uniform": [0.3, 0.5], "normal": [1.0, 2.0]}}}, "not uniform and normal"),
    ({"fields": {"uncertainty.X_hat": {"uniform": ["uncertainty.X_low", 0.5]}}}, "bound 'uncertainty.X_low'"),
    ({"fields": {}}, "sample.fields is empty"),
    ({"fields": {"uncertainty.X_hat": X_BOUNDS}, "replicates": 3}, "sample: and replicates > 1 do not combine"),
    ({"fields": {"trajectory.omega": {"uniform": [1.0, 2.0]}}, "grid": {"trajectory.omega": [1.0, 2.0]}},
     "'trajectory.omega' is varied in grid too"),
    ({"fields": {"uncertainty.X_hat": X_BOUNDS, "uncertainty.X_hat[0]": X_BOUNDS}}, "is drawn too"),
])
def test_a_bad_sample_block_names_the_field_and_the_rule(kw, message):
    fields = kw.pop("fields")
    with pytest.raises(ValidationError, match=message):
        Study(name="mc", sample={"n": 2, "fields": fields}, **kw)


def test_relative_may_perturb_a_varied_field_and_keeps_each_points_value():
    s = study({"trajectory.omega": {"relative": 0.1}}, grid={"trajectory.omega": [1.0, 2.0]}, n=3)
    for r in s.expand():
        u = oracle_uniforms(11, r.replicate, "trajectory.omega", 1)[0]
        assert r.config.trajectory.omega == pytest.approx(r.params["trajectory.omega"])
        assert r.config.trajectory.omega / (0.9 + 0.2 * u) in (pytest.approx(1.0), pytest.approx(2.0))


def test_the_shipped_benchmark_is_paired_and_its_full_version_extends_it():
    small = load_study(ROOT / "experiments" / "benchmark.yaml").expand()
    full = load_study(ROOT / "benchmarks" / "benchmark_full.yaml")
    assert full.sample.n == 32 and full.size == 1120
    first = [r.run_id for r in full.expand(samples=[0, 1])]
    assert len(small) == len(set(first)) == 70 and [r.run_id for r in small] == first
    # the ids of the stored runs: Y_hat's truth (Y_1..Y_9, d0, d1) holds nothing the block draws (d2)
    assert hashlib.sha256(" ".join(r.run_id for r in small).encode()).hexdigest()[:16] == "7b9e5038764b167f"
    example = load_study(ROOT / "examples" / "monte_carlo_metrics.yaml").expand()
    assert hashlib.sha256(" ".join(r.run_id for r in example).encode()).hexdigest()[:16] == "e9d7c139a2b9bc7c"


# --- running one sample ------------------------------------------------------------------------


def test_tsm_run_sample_k_runs_that_sample_and_keeps_the_study_whole(tmp_path, capsys):
    spec = tmp_path / "mc.yaml"
    spec.write_text("name: mc\nbase: {simulation: {t_final: 0.05}, evaluation: {torque_window: [0, 0.05], "
                    "error_window: [0, 0.05]}}\nseed: 5\nsample: {n: 3, fields: {uncertainty.X_hat: "
                    "{uniform: [uncertainty.X_lower, uncertainty.X_upper]}}}\n"
                    "cases: {a: {}, b: {controller: {kind: zergeroglu}}}\n")
    store = tmp_path / "s.h5"
    assert main(["validate", str(spec)]) == 0
    assert "6 runs (2 case(s) x 1 point(s) x 3 paired sample(s))" in capsys.readouterr().out
    assert main(["run", str(spec), "--store", str(store), "--sample", "1", "--jobs", "1", "--no-floor"]) == 0
    idx = ResultStore(store).index("mc")
    expected = {(r.case, r.run_id) for r in load_study(spec).expand() if r.replicate == 1}
    assert set(zip(idx["case"], idx["run_id"], strict=True)) == expected and set(idx["replicate"]) == {1}
    assert main(["run", str(spec), "--store", str(store), "--jobs", "1", "--no-floor"]) == 0
    idx = ResultStore(store).index("mc")
    assert len(idx) == 6 and sorted(idx["replicate"]) == [0, 0, 1, 1, 2, 2]
    x_hat = idx[[f"uncertainty.X_hat[{i}]" for i in range(3)]].to_numpy(float)  # ordinary config columns
    assert len({tuple(x) for x in x_hat}) == 3
    assert main(["run", str(spec), "--store", str(store), "--sample", "3"]) == 2
    assert "sample 3 does not exist" in " ".join(capsys.readouterr().err.split())  # the message wraps at the path


# --- the report's statistics -------------------------------------------------------------------


def frame(values: dict[str, list[float]], status: dict[str, list[str]] | None = None,
          metric: str = "metrics.torque_norm_l2") -> pd.DataFrame:
    """A one-scenario index of cases (each named by its label) over samples, rows shuffled so pairing must use
    replicate."""
    rows = []
    for label, xs in values.items():
        for k, x in enumerate(xs):
            st = (status or {}).get(label, ["ok"] * len(xs))[k]
            rows.append({"case": label, "label": label, "replicate": k, "status": st, **dict.fromkeys(mc.HEADLINE, 1.0),
                         metric: x, mc.ERROR: 1e-4})
    df = pd.DataFrame(rows).sample(frac=1.0, random_state=3).reset_index(drop=True)
    for col in ("evaluation.torque_window[0]", "evaluation.error_window[0]"):
        df[col] = 1.0 if "torque" in col else 5.0
    df["evaluation.torque_window[1]"], df["evaluation.error_window[1]"] = 9.0, 9.0
    return df


def test_claims_pair_by_sample_and_read_the_interval():
    base = np.array([300.0, 420.0, 350.0, 510.0, 390.0])
    lower = frame({C329: list(base - [3.0, 4.0, 2.5, 3.5, 3.0]), C45: list(base)})
    scen = pd.Series("P1", index=lower.index)
    table = mc.claims_table(lower, scen, "c")
    row = next(r for r in table.rows if "L2" in r["claim"])
    iv = row["_interval"]
    d = -np.array([3.0, 4.0, 2.5, 3.5, 3.0])
    half = scipy.stats.t.ppf(0.975, 4) * d.std(ddof=1) / np.sqrt(5)
    assert iv.estimate == pytest.approx(d.mean()) and iv.high == pytest.approx(d.mean() + half)
    assert row["verdict"] == "held"  # unpaired, the spread of base (80) would hide a difference of 3
    higher = frame({C329: list(base + [3.0, 4.0, 2.5, 3.5, 3.0]), C45: list(base)})
    assert next(r for r in mc.claims_table(higher, scen, "c").rows if "L2" in r["claim"])["verdict"] == "not held"
    mixed = frame({C329: list(base + [3.0, -4.0, 2.5, -3.5, 0.0]), C45: list(base)})
    assert next(r for r in mc.claims_table(mixed, scen, "c").rows if "L2" in r["claim"])["verdict"] == "inconclusive"


def test_failures_count_diverged_runs_and_errors_above_the_tolerance():
    df = frame({"x": [1.0, 2.0, 3.0, 4.0]}, status={"x": ["ok", "diverged", "ok", "ok"]})
    df.loc[df["replicate"] == 2, mc.ERROR] = 2e-3
    assert mc.failed(df).sum() == 2
    row = mc.stats_table(df, pd.Series("P1", index=df.index), "s").rows[0]
    rate = row["failure rate [95 % Wilson]"]
    lo, hi = scipy.stats.binomtest(2, 4).proportion_ci(0.95, method="wilson")
    assert (rate.estimate, rate.low, rate.high) == pytest.approx((0.5, lo, hi))
    assert row["completed"] == 3


def test_the_scorecard_names_the_best_complete_controller_and_its_significance():
    base = np.array([300.0, 420.0, 350.0, 510.0])
    df = frame({"a": list(base - 5.0 + [0, 0.1, -0.1, 0]), "b": list(base), "c": list(base - 50)},
               status={"c": ["ok", "ok", "diverged", "ok"]})
    scen = pd.Series("P1", index=df.index)
    row = next(r for r in mc.scorecard(df, scen, "k").rows if "L2" in r["metric"])
    assert (row["best"], row["runner-up"], row["significant"]) == ("a", "b", "yes")  # c diverged once: not a candidate
    df.loc[(df["case"] == "a") & (df["replicate"] == 1), mc.ERROR] = 2e-3  # a misses the tolerance once
    row = next(r for r in mc.scorecard(df, scen, "k").rows if "L2" in r["metric"])
    assert (row["best"], row.get("runner-up")) == ("b", None)
    df2 = frame({"a": list(base + [-5.0, 5.0, -4.0, 4.0]), "b": list(base)})
    row = next(r for r in mc.scorecard(df2, pd.Series("P1", index=df2.index), "k").rows if "L2" in r["metric"])
    assert row["significant"] == "no"


def test_the_drawn_parameters_keep_the_order_of_the_sample_block():
    """The report's columns of drawn values follow the spec, whatever the interpreter's string hash (a set of the
    field names reordered the benchmark's table of runs from one build to the next)."""
    from tsm_pipeline.report.structure import infer_structure

    fields = ["uncertainty.friction.d2", "uncertainty.friction.d0", "robot.X[1]", "uncertainty.friction.d4",
              "uncertainty.friction.d1", "robot.X[0]"]
    df = pd.DataFrame({"case": ["a"] * 4, "replicate": range(4), **{f: [0.1, 0.2, 0.3, 0.4] for f in fields}})
    structure = infer_structure(df, {"sample": {"fields": dict.fromkeys(fields, [0.0, 1.0])}})
    assert [list(p.columns) for p in structure.drawn] == [[f] for f in fields]
