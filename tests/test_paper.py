"""The paper's Section 4 setting, held as data in ``tsm_pipeline.paper``, is the one the code runs and prints."""

from __future__ import annotations

import io
import re
import tokenize
from pathlib import Path

import pytest

from tsm_pipeline import RunConfig, paper
from tsm_pipeline.pipeline.study import load_study
from tsm_pipeline.sim import metrics

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENTS = ROOT / "experiments"


def _value(path: str):
    """The RunConfig default at a dotted path whose union branches are written ``name[kind]``."""
    data: dict = {}
    node = data
    for part in path.split(".")[:-1]:
        name, _, kind = part.partition("[")
        node = node.setdefault(name, {})
        if kind:
            node["kind"] = kind.rstrip("]")
    value = RunConfig.model_validate(data)
    for part in path.split("."):
        value = getattr(value, part.partition("[")[0])
    return value


@pytest.mark.parametrize("path", list(paper.GAINS))
def test_the_schema_defaults_are_the_gains_section_4_prints(path):
    assert _value(path) == paper.GAINS[path]


def test_the_metrics_windows_and_tolerance_are_the_papers():
    assert metrics.torque_norms.__defaults__ == (paper.TORQUE_WINDOW,)
    assert metrics.max_abs_errors.__defaults__[0] == paper.ERROR_WINDOW  # then the task (m, p): the planar (2, 2)
    assert metrics.settling_time.__defaults__[0] == paper.TRACKING_TOLERANCE
    assert RunConfig().simulation.t_final == paper.HORIZON[1]


def test_every_study_case_named_after_a_paper_controller_runs_that_controller():
    """The case names of experiments/*.yaml (eq3.12-3.13, ..., eq4.5) mean the controllers of paper.py."""
    by_case = {c.case: c for c in paper.CONTROLLERS}
    seen = set()
    for spec in sorted(EXPERIMENTS.glob("*.yaml")):
        if spec.name == "paper_base.yaml":
            continue
        for run in load_study(spec).expand():
            if run.case in by_case:
                expected = RunConfig.model_validate({"controller": by_case[run.case].config}).controller
                got = run.config.controller
                # the case fixes the controller's options; a study may vary its gains and epsilons
                assert type(got) is type(expected), (spec.name, run.case)
                for name in by_case[run.case].config:
                    assert getattr(got, name) == getattr(expected, name), (spec.name, run.case, name)
                seen.add(run.case)
    assert seen == set(by_case)


def test_the_printed_torque_norms_belong_to_experiments_1_and_2():
    labels = {c.label for c in paper.CONTROLLERS}
    assert {exp for exp, _ in paper.PRINTED_TORQUE_NORMS} == {"exp1", "exp2"}
    assert {label for _, label in paper.PRINTED_TORQUE_NORMS} <= labels


# Text of the report and of the metrics: the paper's numbers are formatted from paper.py, never typed.
TYPED = re.compile(r"\b(389|611|184\.7|202\.8)\b|\[(5, 9|1, 9|0, 9)\]|\b1e-3\b")


@pytest.mark.parametrize("module", sorted((ROOT / "tsm_pipeline" / "report").glob("*.py")) +
                         [ROOT / "tsm_pipeline" / "sim" / "metrics.py"], ids=lambda p: p.name)
def test_no_paper_number_is_typed_into_a_prose_string(module):
    typed = []
    for tok in tokenize.generate_tokens(io.StringIO(module.read_text()).readline):
        if tok.type == tokenize.STRING and not tok.string.lstrip("rRbBuUfF").startswith(('"""', "'''")):
            if TYPED.search(tok.string):
                typed.append(f"line {tok.start[0]}: {tok.string}")
    assert not typed, f"format these from tsm_pipeline.paper: {typed}"


def test_the_readme_table_of_controllers_runs_the_paper_controllers():
    import yaml

    rows = re.findall(r"^\| (\([^|]+\)) \| `(\{.*\})` \|$", (ROOT / "README.md").read_text(), re.MULTILINE)
    by_label = {c.label: c for c in paper.CONTROLLERS}
    assert {label.replace(" ", "") for label, _ in rows} == set(by_label)
    for label, spec in rows:
        readme = RunConfig.model_validate({"controller": yaml.safe_load(spec)}).controller
        assert readme == RunConfig.model_validate({"controller": by_label[label.replace(" ", "")].config}).controller
