"""The report compares cases, not labels (issue 20): a label says what a case's controller adds, the Monte Carlo
statistics are per case and paired by sample number, CVaR is the mean of the worst tail, a study still being
written says so, and each case has one look in every figure of its study."""

from __future__ import annotations

import itertools
import re
import typing
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tsm_pipeline import paper
from tsm_pipeline.controllers.registry import declarations
from tsm_pipeline.pipeline.reportspec import FigureSpec
from tsm_pipeline.pipeline.runner import run_planned
from tsm_pipeline.pipeline.study import Study, load_study
from tsm_pipeline.report import montecarlo as mc
from tsm_pipeline.report.build import build
from tsm_pipeline.report.catalog import (
    C45,
    C312,
    C323,
    C325,
    C329,
    CASE_DASHES,
    STUDY_NAMES,
    case_styles,
    controller_color,
    family,
    registered_colors,
)
from tsm_pipeline.report.claims import paired_claims
from tsm_pipeline.report.doc import Para, Table
from tsm_pipeline.report.runs import Context, case_labels
from tsm_pipeline.report.stats import Interval, paired_difference
from tsm_pipeline.report.studies import extra_figure, heatmap_figure
from tsm_pipeline.report.studyfigs import draw_heatmaps, draw_mc_boxes
from tsm_pipeline.report.tables import metric_header
from tsm_pipeline.store import ResultStore, flatten

ROOT = Path(__file__).resolve().parents[1]
SHORT = {"simulation": {"t_final": 0.05, "dt": 1e-4, "control_period": 1e-4, "record_period": 1e-2},
         "evaluation": {"torque_window": [0, 0.05], "error_window": [0, 0.05]}}
LAYER, IMPLICIT = {"kind": "tsm", "switching": "boundary_layer"}, {"kind": "tsm", "switching": "implicit"}


def quiet(_text: str) -> None:
    pass


def index_of(study: Study) -> pd.DataFrame:
    """The index rows ``study`` expands into (its flattened configurations), without running anything."""
    return pd.DataFrame([{"study": study.name, "case": r.case, "replicate": r.replicate,
                          **flatten(r.config.model_dump(mode="json"))} for r in study.expand()])


# --- labels ------------------------------------------------------------------------------------


@pytest.mark.parametrize(("controller", "label"), [
    (LAYER, C323),
    (IMPLICIT, f"{C323} switching=implicit"),
    ({"kind": "tsm", "switching": "boundary_layer", "velocities": "differentiator",
      "differentiator": {"discretization": "eigenvalue"}}, f"{C329} differentiator.discretization=eigenvalue"),
    ({"kind": "tsm", "switching": "implicit", "b_nominal": 0.1}, f"{C323} switching=implicit, b_nominal=0.1"),
    ({"kind": "tsm", "objective": False, "velocities": "differentiator"}, f"{C325} velocities=differentiator"),
    ({"kind": "zergeroglu", "robust_term": "implicit"}, f"{C45} robust_term=implicit"),
    ({"kind": "osc", "null_space": "torque"}, "osc null_space=torque"),
    ({"kind": "osc", "pseudo_inverse": "damped", "mu": 0.02}, "osc pseudo_inverse=damped, mu=0.02"),
    ({"kind": "jt_pd", "velocities": "differentiator", "K_p": 5e4}, "jt_pd with (3.27)-(3.28) K_p=50000"),
])
def test_a_label_is_the_papers_name_and_what_the_case_adds_to_it(controller, label):
    study = Study(name="s", base=SHORT, cases={"a": {"controller": {"kind": "tsm"}}, "b": {"controller": controller}})
    family, labels = case_labels(index_of(study))
    assert list(labels) == [C312, label]
    assert label.startswith(family[1]) and "=" not in family[1]


def test_a_setting_varied_within_a_case_is_an_axis_not_part_of_the_label():
    study = Study(name="s", base=SHORT, grid={"controller.epsilon": [0.01, 1.0]},
                  cases={"a": {"controller": LAYER}, "b": {"controller": {**LAYER, "c": 2.0}}})
    _, labels = case_labels(index_of(study))
    assert list(labels) == [C323, C323, f"{C323} c=2", f"{C323} c=2"]


def test_no_two_cases_of_a_shipped_study_share_a_label_unless_their_controllers_are_the_same():
    """Every study of experiments/ and examples/: cases with one label have one controller: section (on the fields
    that do not vary within the case), and the paper's own cases keep the paper's names."""
    specs = [*sorted((ROOT / "experiments").glob("*.yaml")), *sorted((ROOT / "examples").glob("*.yaml"))]
    for path in specs:
        if path.name == "paper_base.yaml":
            continue
        idx = index_of(load_study(path))
        _, labels = case_labels(idx)
        controller = [c for c in idx.columns if c.startswith("controller.")]
        fixed = idx.groupby("case", sort=False)[controller].nunique(dropna=False).le(1).all()
        sections = {case: tuple(g[fixed[fixed].index].iloc[0].astype(str)) for case, g in idx.groupby("case")}
        label_of = dict(zip(idx["case"], labels, strict=True))
        for a in label_of:
            for b in label_of:
                if a < b and label_of[a] == label_of[b]:
                    assert sections[a] == sections[b], (path.name, a, b, label_of[a])
        if path.parent.name == "experiments" and path.stem in ("exp1", "exp2", "benchmark", "step_size"):
            assert {label_of[c.case] for c in paper.CONTROLLERS if c.case in label_of} <= {
                c.label for c in paper.CONTROLLERS}, path.name  # the paper's cases keep the paper's names
    _, servo = case_labels(index_of(load_study(ROOT / "experiments" / "servo_rate.yaml")))
    assert servo.nunique() == 12  # its 12 cases are 12 controllers


# --- the Monte Carlo statistics, per case, end to end ---------------------------------------------


@pytest.fixture(scope="module")
def two_cases(tmp_path_factory) -> tuple[Path, Path, Study]:
    """Two TSM cases that differ only in their switching, 4 paired samples of X_hat: a store that holds samples 0
    and 1 only (a study still being written) and one that holds all 8 runs (two stores, so that the tests hold in
    any order)."""
    study = Study(name="switching", seed=5, base=SHORT,
                  sample={"n": 4, "fields": {"uncertainty.X_hat": {"uniform": ["uncertainty.X_lower",
                                                                               "uncertainty.X_upper"]}}},
                  cases={"layer": {"controller": LAYER}, "implicit": {"controller": IMPLICIT}})
    folder = tmp_path_factory.mktemp("cases")
    partial, whole = folder / "partial.h5", folder / "whole.h5"
    run_planned(study.expand(samples=[0, 1]), partial, jobs=1, floor=False, log=quiet)
    run_planned(study.expand(), whole, jobs=1, floor=False, log=quiet)
    return partial, whole, study


def _report(path: Path, out: Path):
    report = build(path, out, studies=["switching"], processes=1)
    tables = {b.key: b for b in report.blocks if isinstance(b, Table)}
    text = " ".join(b.text for b in report.blocks if isinstance(b, Para))
    return tables, text


def test_a_study_still_being_written_says_how_many_of_its_runs_are_in(two_cases, tmp_path):
    partial, _, _ = two_cases
    _, text = _report(partial, tmp_path / "partial")
    assert "Study `switching` (4 of 8 runs)" in text and "4 of 8 runs, " in text
    assert "2 of them in the store so far" in text


def test_two_cases_that_differ_in_one_option_are_two_controllers_with_one_paired_difference(two_cases, tmp_path):
    _, path, _ = two_cases
    tables, text = _report(path, tmp_path / "whole")
    assert "Study `switching` (8 runs)" in text and "of 8 runs" not in text
    stats = tables["mc_stats_switching"]
    assert [(r["case"], r["controller"], r["samples"]) for r in stats.rows] == [
        ("layer", C323, 4), ("implicit", f"{C323} switching=implicit", 4)]
    (diff,) = tables["mc_differences_switching"].rows
    assert diff["difference"] == f"{C323} switching=implicit minus {C323}"
    idx = ResultStore(path).index("switching")
    by_case = {case: g.set_index("replicate")["metrics.torque_norm_l2"] for case, g in idx.groupby("case")}
    expected = (by_case["implicit"] - by_case["layer"]).to_numpy()
    iv = next(v for k, v in diff.items() if k.startswith("torque norm (L2)"))
    assert iv.n == 4 and iv.estimate == pytest.approx(expected.mean(), rel=1e-12)
    assert {r["metric"].split(" [")[0] for r in tables["scorecard_switching"].rows} >= {"torque norm (L2)"}


# --- pairing, CVaR, the scorecard and the claims on hand-made indexes --------------------------------


def frame(values: dict[str, dict[int, float]], labels: dict[str, str] | None = None,
          metric: str = "metrics.torque_norm_l2", status: dict[tuple[str, int], str] | None = None,
          seed: int = 3) -> pd.DataFrame:
    """A one-scenario index: case -> {sample number: metric}; rows shuffled, so only the sample number pairs."""
    rows = [{"case": case, "label": (labels or {}).get(case, case), "replicate": k,
             "status": (status or {}).get((case, k), "ok"), **dict.fromkeys(mc.HEADLINE, 1.0), mc.ERROR: 1e-4,
             metric: x} for case, xs in values.items() for k, x in xs.items()]
    df = pd.DataFrame(rows).sample(frac=1.0, random_state=seed).reset_index(drop=True)
    df["evaluation.torque_window[0]"], df["evaluation.torque_window[1]"] = 1.0, 9.0
    df["evaluation.error_window[0]"], df["evaluation.error_window[1]"] = 5.0, 9.0
    return df


def _l2(row: dict):
    return next(v for k, v in row.items() if k.startswith("torque norm (L2)"))


def test_pairs_are_the_same_sample_number_whatever_the_row_order_and_missing_samples():
    """Sample k of one case against sample k of the other: the rows are shuffled, b has no sample 2 (not yet run)
    and a sample 5 only b has; the draws differ a lot (100 per sample), the controllers by exactly k + 1."""
    base = {k: 100.0 * k ** 2 for k in range(6)}
    a = {k: base[k] + k + 1 for k in range(5)}
    b = {k: base[k] for k in (0, 1, 3, 4, 5)}
    df = frame({"a": a, "b": b})
    (row,) = mc.differences_table(df, pd.Series("P1", index=df.index), "b", "d").rows
    iv = _l2(row)
    d = np.array([1.0, 2.0, 4.0, 5.0])  # a - b on the samples both ran: 0, 1, 3, 4
    assert iv.n == 4 and iv.estimate == pytest.approx(d.mean(), rel=1e-12)
    assert iv.high - iv.low == pytest.approx(2 * 3.182446305284263 * d.std(ddof=1) / 2, rel=1e-9)  # t_0.975,3


def test_paired_differences_follow_the_studys_order_of_cases():
    """The cases in the order the study declares them (their first rows in the index), not alphabetically."""
    order = ["zeta", "alpha", "mid"]
    df = frame({case: {k: 10.0 * i + k for k in range(3)} for i, case in enumerate(order)})
    df = df.sort_values("case", key=lambda c: c.map(order.index), kind="stable").reset_index(drop=True)
    rows = mc.differences_table(df, pd.Series("P1", index=df.index), "mid", "d").rows
    assert [r["difference"] for r in rows] == ["zeta minus mid", "alpha minus mid"]
    assert [_l2(r).estimate for r in rows] == [-20.0, -10.0]


def test_cvar_is_the_mean_of_the_worst_tenth_of_the_completed_samples_of_each_case():
    """20 completed samples: the worst 2; 15: the worst 1.5 (a partial atom). Diverged runs, whatever error they
    recorded, are not in the tail; the other case's samples neither."""
    ee_a = {k: (k + 1) * 1e-5 for k in range(22)}  # samples 20, 21 diverge with the largest errors
    ee_b = {k: (k + 1) * 2e-5 for k in range(15)}
    df = frame({"a": ee_a, "b": ee_b}, metric=mc.ERROR, status={("a", 20): "diverged", ("a", 21): "diverged"})
    rows = {r["case"]: r for r in mc.stats_table(df, pd.Series("P1", index=df.index), "s").rows}
    cvar = next(k for k in rows["a"] if k.startswith("CVaR"))
    assert rows["a"][cvar] == pytest.approx((20e-5 + 19e-5) / 2, rel=1e-12)
    assert rows["b"][cvar] == pytest.approx((30e-5 + 0.5 * 28e-5) / 1.5, rel=1e-12)
    assert (rows["a"]["samples"], rows["a"]["completed"]) == (22, 20)



def test_a_run_fails_when_it_did_not_complete_or_its_error_exceeds_the_papers_tolerance():
    """The paper's tolerance is "less or equal to 10^-3" m: a run at exactly 1e-3 m succeeds, one completed above it
    fails, and one that did not complete fails whatever error it recorded (or none)."""
    runs = [("ok", 1e-4, False), ("ok", paper.TRACKING_TOLERANCE, False), ("ok", 1.01e-3, True),
            ("ok", np.nan, True), ("diverged", 1e-5, True), ("diverged", np.nan, True)]
    df = frame({"a": {k: e for k, (_, e, _) in enumerate(runs)}}, metric=mc.ERROR,
               status={("a", k): st for k, (st, _, _) in enumerate(runs)})
    np.testing.assert_array_equal(mc.failed(df).to_numpy(), [runs[k][2] for k in df["replicate"]])
    table = mc.stats_table(df, pd.Series("P1", index=df.index), "s")
    (row,) = table.rows
    rate = row["failure rate [95 % Wilson]"]
    assert (rate.estimate, rate.n) == (4 / 6, 6) and (row["samples"], row["completed"]) == (6, 4)
    # Wilson's interval of 4 in 6 by hand: (p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n) = [0.300, 0.903]
    assert table.cell(row, "failure rate [95 % Wilson]") == "67% [30%, 90%]"


def test_the_statistics_table_says_what_each_column_holds():
    """Every column has a value in every row, the headline means are headed by their metric, unit and
    "mean [95 % t]", and a mean is the Student-t interval of the completed samples (by hand: 2 +- 4.3027 / sqrt(3))."""
    df = frame({"a": {k: 1.0 + k for k in range(3)}, "b": {k: 5.0 for k in range(3)}})
    table = mc.stats_table(df, pd.Series("P1", index=df.index), "s")
    means = [f"{metric_header(m, df)}: mean [95 % t]" for m in mc.HEADLINE]
    assert table.columns == ["scenario", "case", "controller", "samples", "completed", "failure rate [95 % Wilson]",
                             "CVaR 10% of max |e^e| [m]", *means]
    assert metric_header("metrics.torque_norm_l2", df) == "torque norm (L2) [1, 9] s [N m s^1/2]"
    assert all(set(table.columns) <= set(row) for row in table.rows)
    a = next(r for r in table.rows if r["case"] == "a")
    assert (a["scenario"], a["controller"], a["samples"], a["completed"]) == ("P1", "a", 3, 3)
    iv = a["torque norm (L2) [1, 9] s [N m s^1/2]: mean [95 % t]"]
    assert (iv.estimate, iv.n) == (2.0, 3)
    assert (iv.low, iv.high) == pytest.approx((2.0 - 4.302652729911275 / 3 ** 0.5, 2.0 + 4.302652729911275 / 3 ** 0.5))
    assert table.cell(a, "torque norm (L2) [1, 9] s [N m s^1/2]: mean [95 % t]") == "2 [-0.4841, 4.484]"
    assert table.sources == dict(zip(means, mc.HEADLINE, strict=True)) and table.key == "s"
    assert all(w in table.caption for w in ("failure rate", "Wilson", "max |e^e| > 1e-3 m", "CVaR at 10%",
                                            "worst tenth of the completed samples", "Student-t"))


def test_cases_with_one_label_are_still_two_rows_named_by_their_case():
    df = frame({"ideal": {k: 10.0 + k for k in range(4)}, "servo": {k: 12.0 + k for k in range(4)}},
               labels={"ideal": C45, "servo": C45})
    scen = pd.Series("P1", index=df.index)
    rows = mc.stats_table(df, scen, "s").rows
    assert sorted((r["case"], r["controller"], r["samples"]) for r in rows) == [
        ("ideal", f"{C45} [ideal]", 4), ("servo", f"{C45} [servo]", 4)]
    card = next(r for r in mc.scorecard(df, scen, "k").rows if "L2" in r["metric"])
    assert (card["best"], card["runner-up"], card["significant"]) == (f"{C45} [ideal]", f"{C45} [servo]", "yes")


def test_the_claims_find_their_controllers_and_compare_only_cases_that_differ_in_the_controller():
    labels = {"tsm": C329, "zerg": C45, "tsm_servo": C329, "zerg_servo": C45, "implicit": f"{C329} switching=implicit",
              "a": C312, "no_a": C325, "layer": C323}
    df = frame({case: {k: 100.0 + k for k in range(3)} for case in labels}, labels=labels)
    servo = {"tsm_servo", "zerg_servo"}
    table = mc.claims_table(df, pd.Series("P1", index=df.index), "c",
                            comparable=lambda a, b: (a in servo) == (b in servo))
    pairs = [re.match(r"(.*) minus (.*?), [a-z]", r["paired difference"]).groups() for r in table.rows]
    found = {f"{c.text} ({p.reading})" for c, p in paired_claims()} == {r["claim"] for r in table.rows}
    assert found  # every claim of the paper finds its two controllers
    assert (f"{C329} [tsm]", f"{C45} [zerg]") in pairs and (f"{C329} [tsm_servo]", f"{C45} [zerg_servo]") in pairs
    assert (f"{C329} [tsm]", f"{C45} [zerg_servo]") not in pairs  # not across conditions
    assert not any("implicit" in p for pair in pairs for p in pair)  # a variant is not the paper's controller



@pytest.mark.parametrize(("differences", "verdict"), [
    ([-3.0, -1.0], "inconclusive"),  # mean -2, but t_0.975,1 s / sqrt(2) = 12.706: [-14.7, 10.7]
    ([-2.1, -2.0], "held"),  # two pairs are enough: [-2.69, -1.41]
    ([2.0, 2.1], "not held"),  # [1.41, 2.69]
    ([-1.0, 1.0], "inconclusive"),
    ([-2.0], "inconclusive"),  # one pair has no interval
    ([], "inconclusive"),
])
def test_a_claim_holds_when_the_paired_interval_lies_below_zero_and_fails_when_above(differences, verdict):
    """The verdict on the paired t interval of ``differences`` (bounds by hand: mean +- 12.706 s / sqrt(2))."""
    iv = paired_difference(np.array(differences), np.zeros(len(differences)))
    assert mc.verdict(iv) == verdict


@pytest.mark.parametrize(("low", "high", "verdict"), [
    (-1.0, 0.0, "inconclusive"),  # an interval that reaches 0 does not lie below it
    (0.0, 1.0, "inconclusive"),
    (-1.0, 0.5, "inconclusive"),
    (0.5, 2.0, "not held"),
    (-2.0, -0.5, "held"),
])
def test_a_verdict_needs_the_whole_interval_on_one_side_of_zero(low, high, verdict):
    assert mc.verdict(Interval((low + high) / 2, low, high, 10)) == verdict


# --- the looks of the cases ---------------------------------------------------------------------


class Recorder:
    """A Drawing that keeps the figure jobs instead of drawing them."""

    def __init__(self):
        self.jobs = {}

    def submit(self, job):
        self.jobs[job.stem] = job


def _context(df: pd.DataFrame, spec: dict) -> tuple[Context, Recorder]:
    drawing = Recorder()
    ctx = Context(source=None, runs=df, fig_dir=Path("unused"), drawing=drawing, specs={df["study"].iloc[0]: spec})
    return ctx, drawing


def test_no_two_cases_share_a_colour_and_a_dash_and_paper_controllers_keep_their_colour():
    labels = [C323, f"{C323} switching=implicit", C329, *[f"{C329} b_nominal={b}" for b in range(12)], C45]
    df = pd.DataFrame({"case": [f"c{i}" for i in range(len(labels))], "label": labels})
    styles = case_styles(df)
    looks = [(s.color, s.dash) for s in styles.values()]
    assert len(set(looks)) == len(looks)
    assert styles["c0"].color == controller_color(C323) and styles["c2"].color == controller_color(C329)
    assert styles[f"c{len(labels) - 1}"].color == controller_color(C45) and styles["c0"].dash == CASE_DASHES[0]
    assert styles["c1"].color != styles["c0"].color  # the variant gets a colour of its own


def test_every_name_a_controller_gives_is_declared_with_a_colour_no_other_controller_has():
    """Each label a declaration's ``name`` gives (over every value of its naming fields) is a declared label, or
    one with the differentiators (3.27)-(3.28), which keeps its colour; no two declared labels share a colour."""
    colors = registered_colors()
    assert len(set(colors.values())) == len(colors), colors
    for decl in declarations():
        fields = decl.schema.model_fields
        choices = [typing.get_args(fields[f.removeprefix("controller.")].annotation) or (True, False)
                   for f in decl.naming]
        for values in itertools.product(*choices):
            label, _ = decl.name(dict(zip(decl.naming, values, strict=True)))
            known = family(label)
            assert known == label or (known and label.startswith(f"{known} with (3.27)")), label
            assert controller_color(label) == colors[known]


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if "panda" in n else n
                                  for n in STUDY_NAMES])  # a Panda study's 16-24 runs read the URDF: 4-7 s
def test_in_a_catalogue_study_each_controller_keeps_its_colour_and_no_case_takes_another_controllers(name):
    """Across the study's controllers the colours are distinct (variants keep their controller's), and a case is
    drawn in its own controller's colour or in one no controller of the study has (planar_arms runs (3.25)-(3.26)
    with (3.23) beside osc, and each of its cases runs six controllers)."""
    study = load_study(ROOT / "experiments" / f"{name}.yaml")
    runs = study.expand([0] if study.sample else None)  # the labels do not depend on the draws
    idx = pd.DataFrame([{"study": study.name, "case": r.case, **flatten(r.config.model_dump(mode="json"))}
                        for r in runs])
    idx["label"] = case_labels(idx)[1]
    by_family = {family(lab) or lab: controller_color(lab) for lab in idx["label"].unique()}
    assert len(set(by_family.values())) == len(by_family), by_family
    styles = case_styles(idx)
    firsts = idx.drop_duplicates("case").set_index("case")["label"]
    for case, style in styles.items():
        own = controller_color(firsts[case])
        assert style.color == own or style.color not in by_family.values(), (case, style)
    for first_case in idx.drop_duplicates("label")["case"]:
        if firsts[first_case] in registered_colors():
            assert styles[first_case].color == controller_color(firsts[first_case]), first_case


def test_a_case_has_the_same_colour_in_the_monte_carlo_boxes_and_the_report_scatter_and_lines():
    spec = {"sample": {"n": 3, "paired": True, "fields": {"uncertainty.X_hat": {}}}}
    df = frame({"layer": {k: 1.0 + k for k in range(3)}, "implicit": {k: 2.0 + k for k in range(3)},
                "zerg": {k: 3.0 + k for k in range(3)}},
               labels={"layer": C323, "implicit": f"{C323} switching=implicit", "zerg": C45})
    df = df.assign(study="mc", run_id=[f"{i:016x}" for i in range(len(df))], order=0.0,
                   **{"controller.epsilon": 0.1}).sort_values(["case", "replicate"]).reset_index(drop=True)
    ctx, drawing = _context(df, spec)
    styles = ctx.styles("mc")
    mc.figure(ctx, "mc", ctx.study("mc"), pd.Series("P1", index=ctx.study("mc").index))
    box = drawing.jobs["study_mc_montecarlo"]
    names = mc.case_names(ctx.study("mc"))
    cases = list(dict.fromkeys(ctx.study("mc")["case"]))
    assert list(box.args[2]) == [names[c] for c in cases] and list(box.args[3]) == [styles[c].color for c in cases]
    st = ctx.structure("mc")
    extra_figure(ctx, "mc", ctx.study("mc"), st, 0,
                 FigureSpec(kind="scatter", x="replicate", y="metrics.torque_norm_l2", by="case"))
    groups = drawing.jobs["study_mc_report0"].args[0]
    assert {g["label"]: g["color"] for g in groups} == {c: styles[c].color for c in cases}


def test_a_report_line_figure_splits_what_it_would_pool_and_says_so():
    """x = epsilon, by = case on an epsilon x lambda_0 grid: a line per case and lambda_0, not the mean over lambda_0
    with bars that would span both of its values."""
    study = Study(name="g", base=SHORT, grid={"controller.epsilon": [0.01, 0.1], "controller.lambda_0": [25.0, 50.0]},
                  cases={"layer": {"controller": LAYER}, "implicit": {"controller": IMPLICIT}})
    idx = index_of(study)
    _, idx["label"] = case_labels(idx)
    idx = idx.assign(run_id=[f"{i:016x}" for i in range(len(idx))], status="ok", order=0.0,
                     **{"metrics.torque_norm_l2": idx["controller.lambda_0"] * 2 + idx["controller.epsilon"]})
    ctx, drawing = _context(idx, study.model_dump(mode="json"))
    fig = extra_figure(ctx, "g", ctx.study("g"), ctx.structure("g"), 0,
                       FigureSpec(kind="line", x="controller.epsilon", y="metrics.torque_norm_l2", by="case"))
    lines = drawing.jobs["study_g_report0"].args[1]
    assert len(lines) == 4 and {line["label"] for line in lines} == {
        f"{c}, controller.lambda_0 = {v}" for c in ("layer", "implicit") for v in (25, 50)}
    for line in lines:  # one run per point: the mean is that run's value, no interval
        lam = 25.0 if line["label"].endswith("25") else 50.0
        np.testing.assert_allclose(line["mean"]["metrics.torque_norm_l2"], 2 * lam + np.array([0.01, 0.1]))
    assert "per value of `controller.lambda_0`" in fig.caption and "no error bars" in fig.caption


def test_a_heat_map_cell_whose_run_failed_is_marked_x_as_its_caption_says():
    study = Study(name="h", base=SHORT, grid={"controller.epsilon": [0.01, 0.1], "controller.lambda_0": [25.0, 50.0]})
    idx = index_of(study)
    _, idx["label"] = case_labels(idx)
    failed = (idx["controller.epsilon"] == 0.01) & (idx["controller.lambda_0"] == 50.0)
    idx = idx.assign(run_id=[f"{i:016x}" for i in range(len(idx))], status=np.where(failed, "diverged", "ok"),
                     order=0.0, **dict.fromkeys(mc.HEADLINE, 1.0))
    ctx, drawing = _context(idx, study.model_dump(mode="json"))
    fig = heatmap_figure(ctx, "h", ctx.study("h"), ctx.structure("h"))
    assert "marked x" in fig.caption
    job = drawing.jobs["study_h_heatmap"]
    figure = draw_heatmaps(*job.args)
    texts = [[t.get_text() for t in ax.texts] for ax in figure.axes if ax.texts]
    assert texts and all(sorted(t) == ["1", "1", "1", "x"] for t in texts)


def test_the_monte_carlo_title_and_key_fit_a_one_scenario_figure():
    panels = [(f"metric {i} with a long header [N m s^1/2]", [[np.arange(4.0), np.arange(4.0) + 1]]) for i in range(4)]
    fig = draw_mc_boxes(panels, ["all"], [C323, f"{C323} switching=implicit, differentiator.discretization=implicit"],
                        ["#009E73", "#0072B2"], "a_study_with_a_long_name: the headline metrics over the Monte Carlo "
                        "samples", hatches=[None, "//"])
    fig.canvas.draw()
    box = fig._suptitle.get_window_extent()
    assert box.x0 >= 0 and box.x1 <= fig.bbox.x1 and box.y1 <= fig.bbox.y1


def test_a_study_of_variants_only_restates_the_claims_on_its_variants():
    """The Panda study has no case labelled (3.29)-(3.30) or (4.5) as such (every case carries the servo loop's
    options); its claims compare the variants of the two controllers, and a variant of a third is left out."""
    labels = {"tsm": f"{C329} switching=implicit", "zerg": f"{C45} with (3.27) robust_term=implicit",
              "other": f"{C323} switching=implicit"}
    df = frame({case: {k: 100.0 + k + (case == "zerg") for k in range(3)} for case in labels}, labels=labels)
    table = mc.claims_table(df, pd.Series("P1", index=df.index), "c")
    pairs = {re.match(r"(.*) minus (.*?), [a-z]", r["paired difference"]).groups() for r in table.rows}
    assert pairs == {(labels["tsm"], labels["zerg"])}
    torque = next(r for r in table.rows if "L2" in r["claim"])
    assert torque["claim"].startswith("(3.29)-(3.30) beats (4.5) on torque") and torque["verdict"] == "held"
