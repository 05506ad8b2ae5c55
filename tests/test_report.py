"""The report stage: built from a small store written with the pipeline's own runner and writer."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tsm_pipeline import paper
from tsm_pipeline.config.identity import run_id
from tsm_pipeline.config.schemas import RunConfig
from tsm_pipeline.pipeline.runner import execute_run
from tsm_pipeline.report import build, build_report, floors
from tsm_pipeline.report import data as report_data
from tsm_pipeline.report.data import StoreSource
from tsm_pipeline.report.doc import Table
from tsm_pipeline.report.runs import Context, derived_columns
from tsm_pipeline.store import ResultStore

# Coarse but complete runs: the full 9 s horizon (metrics need both of the paper's windows) at a 1e-4 s
# step, recorded every 10 ms, so the whole store is written in a few seconds.
FAST = {"simulation": {"dt": 1e-4, "control_period": 1e-4, "record_period": 1e-2}}
TSM312, TSM325, TSM323, TSM329, ZERG = ({"controller": c.config} for c in paper.CONTROLLERS)  # Section 4's order

# study -> [(case, overrides)]
STUDIES = {
    "exp1": [("eq3.12-3.13", TSM312), ("eq3.25-3.26", TSM325)],
    "exp2": [("eq3.29-3.30", TSM329), ("eq4.5", ZERG)],
    "exp3": [("eq3.29-3.30", {**TSM329, "uncertainty": {"noise": {"kind": "wiener", "scale": 1e-3}}})],
    "ablation_epsilon": [("eq3.13-3.23", {"controller": {**TSM323["controller"], "epsilon": eps}})
                         for eps in (1e-2, 1e-1, 1.0)],
    "step_size": [(case, {**ctl, "simulation": {"dt": dt, "control_period": dt, "record_period": 1e-2}})
                  for case, ctl in (("eq3.13-3.23", TSM323), ("eq3.29-3.30", TSM329)) for dt in (1e-3, 1e-4)],
    "as_printed": [("eq4.5", ZERG),
                   ("eq4.5-r-as-printed", {"controller": {"kind": "zergeroglu", "r_sign": "as_printed"}})],
}


def _merge(a: dict, b: dict) -> dict:
    out = dict(a)
    for k, v in b.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


@pytest.fixture(scope="module")
def store_path(tmp_path_factory) -> Path:
    """A store of the six studies above, written by ``runner.execute_run`` and the store's writer."""
    path = tmp_path_factory.mktemp("store") / "results.h5"
    members: dict[str, list] = {}
    records: dict[str, dict] = {}
    for study, cases in STUDIES.items():
        for case, over in cases:
            full = RunConfig.model_validate(_merge(FAST, over))
            rid = run_id(full)
            if rid not in records:
                records[rid] = execute_run(rid, full.model_dump(mode="json"))
            members.setdefault(study, []).append((rid, case, 0))
    with ResultStore(path).writer() as w:
        for rec in records.values():
            w.add(rec)
        for study, rows in members.items():
            w.set_study_members(study, rows)
    return path


@pytest.fixture(scope="module")
def built(store_path, tmp_path_factory):
    out = tmp_path_factory.mktemp("reports")
    report = build(store_path, out, pdf=True)
    return report, out, report.html_path


def _index(store_path) -> pd.DataFrame:
    return StoreSource(store_path).index()


def test_store_has_the_synthetic_studies(store_path):
    idx = _index(store_path)
    assert set(idx["study"]) == set(STUDIES)
    assert "diverged" in set(idx["status"])  # a coarse-step (3.29)-(3.30) and the printed sign of r diverge


def test_every_figure_file_is_created_and_non_empty(built):
    report, out, html = built
    assert html == out / "index.html" and html.stat().st_size > 0
    assert (out / "index.md").stat().st_size > 0
    assert report.figures, "no figures"
    for stem in report.figures:
        for ext in ("png", "pdf"):
            f = out / "figures" / f"{stem}.{ext}"
            assert f.exists() and f.stat().st_size > 1000, f
    for n in range(2, 12):  # the paper's Figs 2-11, each with its full-horizon companion
        assert any(s.startswith(f"fig{n:02d}_") and not s.endswith("_full") for s in report.figures), n
        assert any(s.startswith(f"fig{n:02d}_") and s.endswith("_full") for s in report.figures), n


def test_page_references_only_existing_figures(built):
    _, out, _ = built
    text = (out / "index.html").read_text()
    refs = set(re.findall(r'src="(figures/[^"]+)"', text))
    assert refs and all((out / r).exists() for r in refs)
    md_refs = set(re.findall(r"\]\((figures/[^)]+)\)", (out / "index.md").read_text()))
    assert md_refs == refs


def test_no_section_failed(built):
    _, out, _ = built
    assert "failed to build" not in (out / "index.md").read_text()


def _close(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or a == b
    return a == b


def test_every_table_row_matches_the_metric_in_the_index(built, store_path):
    report, _, _ = built
    idx = _index(store_path).drop_duplicates("run_id").set_index("run_id")

    checked = 0
    for table in (b for b in report.blocks if isinstance(b, Table) and "run" in b.columns):
        assert table.sources, table.key  # every metric column says which index column it shows
        for row in table.rows:
            matches = [rid for rid in idx.index if rid.startswith(row["run"])]
            assert len(matches) == 1, row["run"]
            rec = idx.loc[matches[0]]
            for col, metric in table.sources.items():
                assert _close(row[col], float(rec[metric])), (table.key, metric, row[col], rec[metric])
                checked += 1
    assert checked > 100


def test_golden_torque_norm_table(built, store_path):
    """Table 1 is the store's torque norms, beside the paper's, with the ratios and the floor."""
    report, out, _ = built
    idx = _index(store_path)
    rows = report.table("table1").rows
    assert len(rows) == len(paper.PRINTED_TORQUE_NORMS)
    case_of = {c.label: c.case for c in paper.CONTROLLERS}
    for row in rows:
        rec = idx[(idx["study"] == row["experiment"]) & (idx["case"] == case_of[row["controller"]])].iloc[0]
        printed = paper.PRINTED_TORQUE_NORMS[(row["experiment"], row["controller"])]
        assert row["paper ||v||"] == printed
        assert row["ours, integral reading"] == rec["metrics.torque_norm_integral"]
        assert row["ours, L2 reading"] == rec["metrics.torque_norm_l2"]
        assert row["ours/paper (integral)"] == pytest.approx(rec["metrics.torque_norm_integral"] / printed, rel=1e-12)
        assert row["ours/paper (L2)"] == pytest.approx(rec["metrics.torque_norm_l2"] / printed, rel=1e-12)
        assert row["A-optimal tracker, integral reading"] == rec["metrics.floor_torque_norm_integral"]
        assert row["A-optimal tracker, L2 reading"] == rec["metrics.floor_torque_norm_l2"]
        assert row["max |e^e| [5, 9] [m]"] == rec["metrics.max_abs_ee"]
    md = (out / "index.md").read_text()
    assert "| exp1 | (3.12)-(3.13) | 389 |" in md and "| exp2 | (4.5) | 202.8 |" in md  # as printed in Section 4


def _stored_floor(key: str, reading: str) -> float:
    """The finest level of the stored least-torque study, read straight from its file."""
    study = json.loads(floors.STUDY_FILE.read_text())
    rec = next(r for r in study["floors"] if r["set"] == key and r["reading"] == reading)
    return rec["levels"][-1][reading]


def _motion_set(store_path, rid: str) -> str:
    """The tightest constraint set a stored run's motion respects over [1, 9] s, by the bounds written out."""
    ts = ResultStore(store_path).timeseries(rid, ("q", "qd"))
    w = ts[(ts.index >= 1.0) & (ts.index <= 9.0)]
    q, qd = w[["q1", "q2", "q3"]].to_numpy(), w[["qd1", "qd2", "qd3"]].to_numpy()
    if (q[:, 1] < 0.1).any():
        return "(a)"
    if (np.abs(q) > np.radians(150)).any():
        return "(b)"
    return "(c)" if (np.abs(qd) > np.pi).any() else "(d)"


needs_study = pytest.mark.skipif(floors.stored_study() is None, reason="no stored least-torque study")


@needs_study
def test_table1_gives_every_run_its_distance_to_the_least_torque_floor(built, store_path):
    report, _, _ = built
    idx = _index(store_path)
    case_of = {c.label: c.case for c in paper.CONTROLLERS}
    names = {"(a)": "kinematics", "(b)": "elbow", "(c)": "range", "(d)": "speed"}
    for row in report.table("table1").rows:
        rec = idx[(idx["study"] == row["experiment"]) & (idx["case"] == case_of[row["controller"]])].iloc[0]
        assert row["least-torque set"] == _motion_set(store_path, rec["run_id"])
        for reading, col in (("l2", "L2"), ("integral", "integral")):
            floor = _stored_floor(names[row["least-torque set"]], reading)
            assert row[f"ours/least-torque ({col})"] == pytest.approx(rec[f"metrics.torque_norm_{reading}"] / floor,
                                                                        rel=1e-6)


@needs_study
def test_the_floors_section_shows_the_floors_their_convergence_and_the_check(built, store_path):
    report, out, _ = built
    rows = report.table("least_torque_floors").rows
    assert [r["constraint set"][:3] for r in rows] == ["(a)", "(b)", "(c)", "(d)"]
    for r, key in zip(rows, ("kinematics", "elbow", "range", "speed"), strict=True):
        assert r["floor, L2"] == pytest.approx(_stored_floor(key, "l2"), rel=1e-9)  # re-evaluated, reproduced
        assert r["inside its set"] == "yes"
    assert [r["floor, L2"] for r in rows] == sorted(r["floor, L2"] for r in rows)  # nested sets: rising floors
    conv = report.table("least_torque_convergence").rows
    assert len(conv) == 8 and all(abs(r["last change"]) < 1e-3 for r in conv)
    dist = report.table("least_torque_distance").rows
    idx = _index(store_path).drop_duplicates("run_id")
    tracking = idx[(idx["status"] == "ok") & (idx["metrics.max_abs_ee"] <= paper.TRACKING_TOLERANCE)]
    assert sum(r["runs meeting the tolerance"] for r in dist) == len(tracking)
    assert min(r["least L2 / its floor"] for r in dist) > 1.0
    md = (out / "index.md").read_text()
    assert "none lies below the floor of its constraint set" in md
    assert "least_torque_motion.png" in md


def test_a_run_below_its_floor_is_reported_as_an_unconverged_optimiser():
    """The check itself: a floor above a tracking run's torque must be called out, with the run."""
    fl = floors.Floors("k", tuple({"set": key, "reading": r, "check": {r: 1e3, "inside": True, "task_error": 0.0}}
                                  for key in ("kinematics", "elbow", "range", "speed") for r in ("l2", "integral")),
                       "a test", {})
    dist = pd.DataFrame([{"study": "exp2", "label": "(4.5)", "case": "eq4.5", "run_id": "abcdef", "set": "speed",
                          "l2": 169.0, "integral": 470.0, "over_l2": 0.169, "over_integral": 0.47}])
    text = floors._check(dist, fl)
    assert "The optimiser has not converged" in text and "`abcdef`" in text
    assert "none lies below" in floors._check(dist.assign(over_l2=1.2, over_integral=1.1), fl)
    records = (*fl.records[:-1], {**fl.records[-1], "check": {"integral": 1e3, "inside": False, "task_error": 0.0}})
    assert "fail their own check" in floors._check(dist, floors.Floors("k", records, "a test", {}))


def test_claims_have_a_verdict_and_a_number(built):
    report, _, _ = built
    rows = report.table("claims").rows
    assert len(rows) >= 5
    for row in rows:
        assert row["verdict"] in ("held", "not held", "no data")
        assert re.search(r"\d", row["evidence (from the store)"])


def test_the_claims_table_is_the_claims_declared_as_data_in_their_order(built):
    """report.claims.CLAIMS is the one declaration the claims table reads: its rows with an experiment form."""
    from tsm_pipeline.report.claims import CLAIMS

    report, _, _ = built
    rows = report.table("claims").rows
    assert [(r["claim"], r["where"]) for r in rows] == [(c.text, c.source) for c in CLAIMS if c.experiment]
    assert len({c.text for c in CLAIMS}) == len(CLAIMS)


def test_missing_study_is_listed_with_its_command_not_a_crash(store_path, tmp_path):
    html = build_report(store_path, tmp_path, studies=["as_printed", "ablation_noise"])
    md = (tmp_path / "index.md").read_text()
    assert html.exists()
    assert "Studies not in the store" in md and "tsm run experiments/ablation_noise.yaml" in md
    assert "## The 'as printed' variants" in md and "## Experiment 1" not in md


def test_report_of_a_store_that_does_not_exist(tmp_path):
    html = build_report(tmp_path / "nowhere.h5", tmp_path / "out")
    md = (tmp_path / "out" / "index.md").read_text()
    assert html.exists() and "0 distinct runs" in md
    assert all(f"tsm run experiments/{s}.yaml" in md for s in ("exp1", "exp2", "exp3", "step_size"))


def test_header_records_store_runs_commit_version_and_time(built, store_path):
    report, _, _ = built
    header = {r[""]: r["value"] for r in report.table("header").rows}
    assert str(store_path) in header["store"]
    assert header["runs"].startswith(f"{_index(store_path)['run_id'].nunique()} distinct runs")
    assert header["package version"].startswith("tsm_pipeline ")
    assert re.match(r"`([0-9a-f]{40}(\+dirty)?|unknown)`", header["git commit"])
    assert header["built"].endswith("UTC")


def test_build_report_accepts_a_result_store_object(store_path, tmp_path):
    """The CLI passes its ResultStore; a path works too."""
    assert build_report(ResultStore(store_path), tmp_path, studies=["exp3"]).exists()


def test_the_report_reads_the_store_names_without_renaming(store_path):
    """The index and the time series reach the sections exactly as the store returns them."""
    store = ResultStore(store_path)
    ctx = Context.from_source(StoreSource(store_path), Path("unused"))
    stored = store.index()
    assert list(ctx.runs.columns[: len(stored.columns)]) == list(stored.columns)
    added = set(ctx.runs.columns) - set(stored.columns)
    assert added <= {*derived_columns(stored).columns, *report_data.METRIC_COLUMNS}
    rid = stored.run_id.iloc[0]
    pd.testing.assert_frame_equal(ctx.ts(rid), store.timeseries(rid))
    assert not [name for name in dir(report_data) if "normalis" in name or "rename" in name]


def test_derived_columns_from_the_index_match_the_configurations(store_path):
    """label, noise level, X_hat error and options come from index columns; check them against each run's config."""
    store = ResultStore(store_path)
    idx = store.index().drop_duplicates("run_id").reset_index(drop=True)
    facts = derived_columns(idx)
    labels = {c.label: c for c in paper.CONTROLLERS}
    assert set(labels) <= set(facts["label"])
    for (_, row), (_, fact) in zip(idx.iterrows(), facts.iterrows(), strict=True):
        cfg = store.config(row["run_id"])
        ctl = cfg.controller.model_dump(mode="json")
        if fact["label"] in labels:  # a paper controller: its config is a subset of the run's
            assert labels[fact["label"]].config.items() <= ctl.items(), (fact["label"], ctl)
        noise = cfg.uncertainty.noise
        assert fact["noise_level"] == getattr(noise, "std", getattr(noise, "scale", 0.0))
        assert fact["x_hat_error"] == pytest.approx(np.linalg.norm(np.subtract(cfg.uncertainty.X_hat, cfg.robot.X)))
        options = dict(item.split("=", 1) for item in fact["options"].split("; ") if item)
        if cfg.controller.kind == "zergeroglu":
            assert options.get("controller.kind") == "zergeroglu"
            assert ("controller.r_sign" in options) == (cfg.controller.r_sign == "as_printed")
        if cfg.simulation.dt != RunConfig().simulation.dt:
            assert float(options["simulation.dt"]) == cfg.simulation.dt
        assert "robot.X" not in options and "uncertainty.X_hat" not in options  # the paper's values


def test_a_figure_laid_out_once_is_the_image_savefig_lays_out_twice(tmp_path):
    """style.save lays a figure out once before saving; matplotlib's own savefig (a hidden pass, then the image,
    the layout engine run before each) is the oracle: the same pixels, for constrained and tight layouts with
    titles, log axes and a legend outside the axes; only the PNG's compression differs (faster, larger file). The
    second figure saved reuses the first one's mathtext parses (``style.share_mathtext``): the same pixels too."""
    import matplotlib.image as mpimg
    import matplotlib.pyplot as plt

    from tsm_pipeline.report.style import report_style, save

    def figure(layout: str):
        fig, axes = plt.subplots(2, 2, layout=layout)
        t = np.linspace(0.0, 9.0, 2000)
        for i, ax in enumerate(axes.flat):
            ax.semilogy(t, np.exp(-t) * (i + 1) + 1e-9, label=f"run {i}")
            ax.set_title(f"panel {i}: $\\|e^e\\|$ [m]")
            ax.set_xlabel("t [s]")
        fig.suptitle("a suptitle")
        if layout == "constrained":
            fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="outside lower center")
        return fig

    for layout in ("constrained", "tight"):
        with report_style():
            save(figure(layout), tmp_path / "once", layout)
            fig = figure(layout)
            fig.savefig(tmp_path / f"{layout}_twice.png")
            plt.close(fig)
        once, twice = mpimg.imread(tmp_path / "once" / f"{layout}.png"), mpimg.imread(tmp_path / f"{layout}_twice.png")
        assert once.shape == twice.shape and np.array_equal(once, twice), layout
        assert (tmp_path / "once" / f"{layout}.png").stat().st_size > (tmp_path / f"{layout}_twice.png").stat().st_size


def test_the_mathtext_of_one_figure_is_not_parsed_again_for_the_next(tmp_path):
    """Every figure a process saves shares one mathtext parser and its cache: a second figure with the same
    log-axis tick labels and symbols parses nothing (matplotlib alone gives each figure's renderer a new parser)."""
    import matplotlib.pyplot as plt
    from matplotlib.mathtext import MathTextParser

    from tsm_pipeline.report.style import report_style, save

    def figure():
        fig, ax = plt.subplots()
        ax.semilogy(np.linspace(0.0, 9.0, 100), np.logspace(0, -6, 100))
        ax.set_title("$\\|e^e\\|$ and $|e^a|$ [m]")
        return fig

    cache = MathTextParser._parse_cached
    with report_style():
        save(figure(), tmp_path, "first")
        before = cache.cache_info()
        save(figure(), tmp_path, "second")
    after = cache.cache_info()
    assert after.misses == before.misses and after.hits > before.hits


def test_a_forked_drawing_process_does_not_inherit_the_shared_mathtext_parser():
    """Its fonts' FreeType faces would share file offsets with the parent's (concurrent glyph loads then fail)."""
    import os

    from tsm_pipeline.report import style

    saved, style._mathtext_parser = style._mathtext_parser, object()
    try:
        pid = os.fork()
        if pid == 0:
            os._exit(0 if style._mathtext_parser is None else 1)
        _, status = os.waitpid(pid, 0)
        assert os.waitstatus_to_exitcode(status) == 0
        assert style._mathtext_parser is not None  # the parent keeps its own
    finally:
        style._mathtext_parser = saved
