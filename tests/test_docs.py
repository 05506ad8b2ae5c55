"""The documentation runs and stays inside the repository: the tutorial's code blocks are executed, and every
relative link of README, docs/ and a generated report (also one written with --out elsewhere) resolves
inside the repository or the report folder."""

from __future__ import annotations

import html.parser
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path
from urllib.parse import unquote, urlparse

import pytest

from tsm_pipeline.config.identity import run_id
from tsm_pipeline.config.schemas import RunConfig
from tsm_pipeline.pipeline.runner import execute_run
from tsm_pipeline.store import ResultStore

ROOT = Path(__file__).resolve().parents[1]
TSM = str(Path(sys.executable).with_name("tsm"))
TUTORIAL = ROOT / "docs" / "tutorial.md"
BLOCK = re.compile(r"(?:<!-- file: (?P<file>\S+) -->\n)?```(?P<lang>\w*)\n(?P<body>.*?)```", re.S)
MD_LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")


def blocks(path: Path) -> list[tuple[str, str | None, str]]:
    """(language, file name or None, text) of every fenced code block of a Markdown file, in order."""
    return [(m["lang"], m["file"], m["body"]) for m in BLOCK.finditer(path.read_text(encoding="utf-8"))]


def run_shell(text: str, cwd: Path) -> None:
    """Run each command line of a bash block (``tsm`` is this environment's entry point)."""
    for line in text.splitlines():
        line = line.split("  #")[0].strip()
        if not line or line.startswith("#"):
            continue
        args = shlex.split(line)
        assert args[0] == "tsm", f"the tutorial runs tsm commands only: {line}"
        proc = subprocess.run([TSM, *args[1:]], cwd=cwd, capture_output=True, text=True, timeout=1800,
                              env={**os.environ, "MPLBACKEND": "Agg"})
        assert proc.returncode == 0, f"{line}\n{proc.stdout}\n{proc.stderr}"


@pytest.mark.slow
def test_the_tutorial_runs_as_written(tmp_path, monkeypatch):
    found = blocks(TUTORIAL)
    assert [lang for lang, _, _ in found] == ["yaml", "bash", "bash", "python", "python", "bash"]
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "tutorial"}
    for lang, file, text in found:
        if lang == "yaml":
            assert file, "a YAML block of the tutorial names the file it is (<!-- file: NAME -->)"
            (tmp_path / file).write_text(text, encoding="utf-8")
        elif lang == "bash":
            run_shell(text, tmp_path)
        else:
            exec(compile(text, str(TUTORIAL), "exec"), namespace)  # noqa: S102 - the tutorial is the test input
    # what the text promises
    summary, long = namespace["summary"], namespace["long"]
    assert len(summary) == 4 and (summary[("metrics.max_abs_ee", "count")] == 3).all()
    assert list(long.columns[:2]) == ["run_id", "t"] and long["run_id"].nunique() == 6
    assert (tmp_path / "ee_norm.png").stat().st_size > 0
    page = (tmp_path / "my_report" / "index.html").read_text(encoding="utf-8")
    assert 'id="my-study"' in page and (tmp_path / "my_report" / "interpretation.md").is_file()
    assert "controller.epsilon" in page and "95 % Student-t" in page
    _the_tutorial_answers_its_question(ResultStore(tmp_path / "my.h5").index())


def _the_tutorial_answers_its_question(idx) -> None:
    """Section 6 of the tutorial: every run settles before its windows open and tracks within 1e-3 m; epsilon
    moves the error (about linearly) and the chattering, lambda_0 the settling time; the torque norm does not
    move; the seeds differ."""
    assert (idx["status"] == "ok").all() and len(idx) == 12
    assert (idx["metrics.max_abs_ee"] <= 1e-3).all()
    assert (idx["metrics.settling_time"] < idx["evaluation.torque_window[0]"]).all()
    m = idx.groupby(["controller.lambda_0", "controller.epsilon"])[
        ["metrics.max_abs_ee", "metrics.chattering_index", "metrics.settling_time", "metrics.torque_norm_l2"]].mean()
    for lam in (51.0, 102.0):
        fine, wide = m.loc[(lam, 0.03)], m.loc[(lam, 0.3)]
        assert 5 < wide["metrics.max_abs_ee"] / fine["metrics.max_abs_ee"] < 30
        assert wide["metrics.chattering_index"] < 0.5 * fine["metrics.chattering_index"]
    assert (m.loc[102.0, "metrics.settling_time"] < 0.5 * m.loc[51.0, "metrics.settling_time"]).all()
    assert m["metrics.torque_norm_l2"].max() / m["metrics.torque_norm_l2"].min() < 1.001
    assert idx.groupby(["controller.lambda_0", "controller.epsilon"])["metrics.max_abs_ee"].nunique().min() == 3


def test_the_tutorials_study_settles_and_epsilon_moves_its_error():
    """The fast twin of the tutorial's claims: two of its runs in-process (epsilon 0.03 and 0.3 at lambda_0 = 51)."""
    import yaml

    from tsm_pipeline import simulate

    spec = yaml.safe_load(next(text for lang, _, text in blocks(TUTORIAL) if lang == "yaml"))
    runs = {eps: simulate({**spec["base"], "controller": {**spec["base"]["controller"], "epsilon": eps}})
            for eps in (0.03, 0.3)}
    m = {eps: r.metrics() for eps, r in runs.items()}
    assert all(r.status == "ok" for r in runs.values())
    assert all(x["max_abs_ee"] <= 1e-3 and x["settling_time"] < spec["base"]["evaluation"]["torque_window"][0]
               for x in m.values())
    assert m[0.3]["max_abs_ee"] > 5 * m[0.03]["max_abs_ee"]
    assert m[0.3]["chattering_index"] < 0.5 * m[0.03]["chattering_index"]


def test_the_tutorials_error_example_is_what_validate_says(tmp_path):
    spec = next(text for lang, _, text in blocks(TUTORIAL) if lang == "yaml")
    (tmp_path / "s.yaml").write_text(spec.replace("x: controller.epsilon,", "x: controller.epsilom,"))
    proc = subprocess.run([TSM, "validate", "s.yaml"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2
    assert "report[0].x = 'controller.epsilom' is not a column of this study's runs" in proc.stderr
    assert "Did you mean 'controller.epsilon'" in proc.stderr


# --- links ----------------------------------------------------------------------------------------


class _Links(html.parser.HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.links: list[str] = []
        self.ids: set[str] = set()

    def handle_starttag(self, tag, attrs) -> None:
        for name, value in attrs:
            if name in ("href", "src") and value:
                self.links.append(value)
            if name == "id" and value:
                self.ids.add(value)


def relative_links(path: Path) -> list[str]:
    """The links of a Markdown or HTML file that are not URLs with a scheme (http:, mailto:)."""
    text = path.read_text(encoding="utf-8")
    if path.suffix == ".html":
        parser = _Links()
        parser.feed(text)
        found = parser.links
    else:
        text = re.sub(r"```.*?```", "", text, flags=re.S)  # code is not a link: fenced blocks
        text = re.sub(r"`[^`\n]*`", "", text)  # and inline code
        found = MD_LINK.findall(text)
    return [link for link in found if not urlparse(link).scheme]


def broken_links(path: Path, root: Path) -> list[str]:
    """Relative links of ``path`` that do not resolve to an existing file inside ``root`` (or to an anchor of
    the page itself, for HTML)."""
    bad = []
    ids = set()
    if path.suffix == ".html":
        parser = _Links()
        parser.feed(path.read_text(encoding="utf-8"))
        ids = parser.ids
    for link in relative_links(path):
        target, _, anchor = link.partition("#")
        if not target:
            if path.suffix == ".html" and anchor not in ids:
                bad.append(f"{path.name}: #{anchor} has no element with that id")
            continue
        resolved = (path.parent / unquote(target)).resolve()
        if not resolved.is_relative_to(root.resolve()):
            bad.append(f"{path}: {link} points outside {root}")
        elif not resolved.exists():
            bad.append(f"{path}: {link} does not exist")
    return bad


def repository_docs() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def test_every_relative_link_of_the_readme_and_docs_resolves_inside_the_repository():
    docs = repository_docs()
    assert ROOT / "docs" / "tutorial.md" in docs and ROOT / "docs" / "interpretation.md" in docs
    bad = [problem for path in docs for problem in broken_links(path, ROOT)]
    assert not bad, "\n".join(bad)
    readme = relative_links(ROOT / "README.md")  # the checker sees the links it must
    assert {"docs/tutorial.md", "docs/interpretation.md", "docs/report.md"} <= set(readme), readme


def test_nothing_in_the_repository_refers_to_the_team_desk_outside_it():
    """The interpretation is ours (docs/interpretation.md): no file that ships points to ../shared or its notes."""
    shipped = [*repository_docs(), *ROOT.glob("tsm_pipeline/**/*.py"), *ROOT.glob("experiments/*.yaml"),
               *ROOT.glob("examples/*.yaml"), ROOT / "Makefile", ROOT / "pyproject.toml"]
    outside = re.compile(r"\.\./shared|/work/shared|shared/paper")
    bad = [f"{p.relative_to(ROOT)}:{i}" for p in shipped
           for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1) if outside.search(line)]
    assert not bad, bad


def test_the_link_checker_catches_links_that_leave_the_folder_or_do_not_exist(tmp_path):
    (tmp_path / "inside").mkdir()
    (tmp_path / "inside" / "there.md").write_text("x")
    page = tmp_path / "inside" / "page.md"
    page.write_text("[a](there.md) [b](../outside.md) [c](missing.md) [d](https://example.org/x) "
                    "`[e](../shared/x.md)`\n```\n[f](nowhere.md)\n```\n")
    (tmp_path / "outside.md").write_text("x")
    bad = broken_links(page, tmp_path / "inside")
    assert len(bad) == 2 and "outside" in bad[0] and "missing.md does not exist" in bad[1]


@pytest.fixture(scope="module")
def tiny_store(tmp_path_factory) -> Path:
    """One coarse run of a user study and one of exp1, so that the report has a generated and a paper section."""
    path = tmp_path_factory.mktemp("links") / "r.h5"
    with ResultStore(path).writer() as w:
        for study, extra in (("mine", {"controller": {"epsilon": 0.2, "switching": "boundary_layer"}}),
                             ("exp1", {})):
            cfg = RunConfig.model_validate({"simulation": {"t_final": 0.3, "dt": 1e-4, "control_period": 1e-4,
                                                           "record_period": 1e-2},
                                            "evaluation": {"torque_window": [0, 0.3], "error_window": [0, 0.3]},
                                            **extra})
            w.add(execute_run(run_id(cfg), cfg.model_dump(mode="json")))
            w.set_study_members(study, [(run_id(cfg), "c", 0)])
    return path


@pytest.mark.slow
@pytest.mark.parametrize("where", ["inside", "elsewhere"])
def test_every_link_of_a_generated_report_resolves_inside_its_folder(tiny_store, tmp_path, where):
    """A report written into the repository's reports/ layout or with --out anywhere else: its pages link only
    to files inside the report folder (figures, the copy of docs/interpretation.md) and to their own anchors."""
    out = tmp_path / "reports" if where == "inside" else tmp_path / "far" / "away" / "rep"
    proc = subprocess.run([TSM, "report", "--store", str(tiny_store), "--out", str(out), "--jobs", "1"],
                          capture_output=True, text=True, timeout=1800, env={**os.environ, "MPLBACKEND": "Agg"})
    assert proc.returncode == 0, proc.stderr
    pages = [out / "index.html", out / "index.md", out / "interpretation.md"]
    assert all(p.is_file() for p in pages)
    links = [link for p in pages for link in relative_links(p)]
    assert any(link == "interpretation.md" for link in links) and any(link.startswith("figures/") for link in links)
    bad = [problem for p in pages for problem in broken_links(p, out)]
    assert not bad, "\n".join(bad)
    assert (out / "interpretation.md").read_text(encoding="utf-8") == \
        (ROOT / "docs" / "interpretation.md").read_text(encoding="utf-8")


def test_a_report_of_another_setting_does_not_optimise_floors_unasked(tiny_store, tmp_path, monkeypatch):
    """exp1 at another torque window: the floors section says how to compute its floors instead of spending minutes
    on them, and Table 1 leaves their columns empty (tsm report --compute-floors opts in)."""
    from tsm_pipeline.report import floors
    from tsm_pipeline.report.build import build

    def refuse(cfg):
        raise AssertionError("the report optimised a floor it was not asked to")

    monkeypatch.setattr(floors, "_computed", refuse)
    report = build(tiny_store, tmp_path / "out", studies=["exp1"], processes=1)
    text = (tmp_path / "out" / "index.md").read_text(encoding="utf-8")
    assert "tsm report --compute-floors" in text and "failed to build" not in text
    assert all("over_least_L2" not in row for row in report.table("table1").rows)
