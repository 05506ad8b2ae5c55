"""The tsm command: help with examples, clean errors, run / ls / show / validate / report, exit codes."""

from __future__ import annotations

import functools
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from tsm_pipeline import ResultStore
from tsm_pipeline.cli import EXIT_BROKEN_PIPE, build_parser, main, quote_columns

TSM = str(Path(sys.executable).with_name("tsm"))
SPEC = """\
name: tiny
base: {simulation: {t_final: 0.05}, evaluation: {torque_window: [0, 0.05], error_window: [0, 0.05]}}
grid: {simulation.seed: [5, 50]}
cases:
  eq3.13-3.23: {controller: {kind: tsm, switching: boundary_layer}}
  eq4.5: {controller: {kind: zergeroglu}}
"""


@pytest.fixture
def spec(tmp_path) -> Path:
    path = tmp_path / "tiny.yaml"
    path.write_text(SPEC)
    return path


@pytest.mark.parametrize("command", ["run", "validate", "ls", "show", "report", "rm", "gc"])
def test_help_of_every_command_has_examples(command, capsys):
    with pytest.raises(SystemExit) as info:
        build_parser().parse_args([command, "--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert "examples:" in out and f"tsm {command}" in out


def test_validate_prints_the_runs_per_study(spec, capsys):
    assert main(["validate", str(spec)]) == 0
    out = capsys.readouterr().out
    assert "tiny: 4 runs (2 case(s) x 2 point(s) x 1 replicate(s)), 4 distinct ids" in out


def test_errors_are_one_clear_paragraph_without_traceback(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\ngrid: {controller.epsilonn: [0.1]}\n")
    assert main(["validate", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tsm validate: error:") and "'controller.epsilonn'" in err and "Did you mean" in err
    assert "Traceback" not in err


def test_debug_shows_the_traceback(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nbase: {controller: {epsilon: -1}}\n")
    with pytest.raises(Exception, match=r"controller\.tsm\.epsilon"):
        main(["validate", str(bad), "--debug"])


def test_run_ls_show_round_trip(spec, tmp_path, capsys):
    store = tmp_path / "r.h5"
    assert main(["run", str(spec), "--store", str(store), "--dry-run", "--jobs", "1"]) == 0
    out = capsys.readouterr().out
    assert "simulation.seed=5" in out and "4 new" in out and "4 would run" in out
    assert "Estimated cost on 1 worker(s): about" in out and "needs --yes" not in out
    assert not store.exists()

    assert main(["run", str(spec), "--store", str(store), "--jobs", "2"]) == 0
    err = capsys.readouterr().err
    assert "[4/4]" in err and "4 run now: 4 ok" in err

    assert main(["run", str(spec), "--store", str(store), "--dry-run"]) == 0
    assert "0 would run" in capsys.readouterr().out
    assert main(["run", str(spec), "--store", str(store)]) == 0
    assert "4 already complete" in capsys.readouterr().err

    assert main(["ls", "--store", str(store)]) == 0
    out = capsys.readouterr().out
    assert out.count("tiny") == 4 and "controller.kind" in out and "metrics.torque_norm_l2" in out
    assert main(["ls", "--store", str(store), "--where", "controller.kind == 'tsm' and simulation.seed > 10",
                 "--columns", "run_id", "case", "metrics.*", "--format", "csv"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 2 and lines[0].startswith("run_id,case,metrics.") and ",eq3.13-3.23," in lines[1]
    rid = lines[1].split(",")[0]

    assert main(["show", rid[:6], "--store", str(store)]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"run {rid}: ok") and "in study tiny, case eq3.13-3.23" in out
    assert "torque_norm_l2" in out and "switching: boundary_layer" in out
    assert main(["show", "zzzz", "--store", str(store)]) == 2
    assert "no run id starts with 'zzzz'" in capsys.readouterr().err


def test_a_failed_run_gives_exit_code_1_and_says_how_to_retry(spec, tmp_path, capsys, monkeypatch):
    from test_runner import exploding_simulate

    import tsm_pipeline.pipeline.runner as runner

    monkeypatch.setattr(runner, "run_planned", functools.partial(runner.run_planned, simulate_fn=exploding_simulate))
    store = tmp_path / "r.h5"
    assert main(["run", str(spec), "--store", str(store)]) == 1
    err = capsys.readouterr().err
    assert "FAILED" in err and "2 run(s) failed" in err and "--retry-failed" in err
    assert main(["run", str(spec), "--store", str(store)]) == 1  # still failed, nothing recomputed
    assert "2 failed earlier and were not retried" in capsys.readouterr().err
    assert main(["ls", "--store", str(store), "--status", "failed", "--columns", "run_id", "error"]) == 0
    assert capsys.readouterr().out.count("FloatingPointError: deliberate failure") == 2


def test_a_locked_store_stops_at_once(spec, tmp_path, capsys):
    store = ResultStore(tmp_path / "r.h5")
    with store.writer():
        assert main(["run", str(spec), "--store", str(store.path), "--no-floor"]) == 2
    err = capsys.readouterr().err
    assert "being written by another tsm run" in err and "--wait" in err and "Traceback" not in err


def test_force_asks_for_confirmation(spec, tmp_path, capsys, monkeypatch):
    store = tmp_path / "r.h5"
    assert main(["run", str(spec), "--store", str(store), "--no-floor"]) == 0
    monkeypatch.setattr(sys.stdin, "isatty", lambda: False)
    assert main(["run", str(spec), "--store", str(store), "--force"]) == 2
    assert "add --yes to confirm" in " ".join(capsys.readouterr().err.split())  # the message wraps at the path
    assert main(["run", str(spec), "--store", str(store), "--force", "--yes", "--no-floor"]) == 0
    assert "4 run now: 4 ok" in capsys.readouterr().err


def test_shared_base_files_are_skipped(tmp_path, capsys):
    (tmp_path / "base.yaml").write_text("simulation: {t_final: 0.05}\n"
                                        "evaluation: {torque_window: [0, 0.05], error_window: [0, 0.05]}\n")
    (tmp_path / "s.yaml").write_text("name: s\ninclude: base.yaml\n")
    assert main(["validate", str(tmp_path / "base.yaml"), str(tmp_path / "s.yaml")]) == 0
    captured = capsys.readouterr()
    assert "shared base file" in captured.err and "s: 1 runs" in captured.out


def test_report_of_a_store_not_yet_run_lists_each_study_with_its_command(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a fresh checkout: the default store does not exist yet
    out = tmp_path / "report"
    assert main(["report", "--out", str(out)]) == 0
    assert "no store at store/results.h5 yet" in capsys.readouterr().err
    page = (out / "index.md").read_text()
    for name in ("exp1", "exp2", "exp3", "ablation_noise", "step_size"):
        assert f"tsm run experiments/{name}.yaml" in page


def test_quote_columns_backticks_dotted_names_only_outside_strings():
    cols = ["controller.epsilon", "metrics.torque_norm_l2", "uncertainty.X_hat[0]", "status"]
    assert quote_columns("controller.epsilon > 0.1 and status == 'controller.epsilon'", cols) == \
        "`controller.epsilon` > 0.1 and status == 'controller.epsilon'"
    assert quote_columns("uncertainty.X_hat[0] < 0.45", cols) == "`uncertainty.X_hat[0]` < 0.45"


def test_console_script_errors_are_clean(tmp_path):
    ok = subprocess.run([TSM, "--help"], capture_output=True, text=True)
    assert ok.returncode == 0 and "tsm COMMAND --help" in ok.stdout
    missing = subprocess.run([TSM, "ls", "--store", str(tmp_path / "none.h5")], capture_output=True, text=True)
    assert missing.returncode == 2
    assert missing.stderr.startswith("tsm ls: error: no result store at") and "Traceback" not in missing.stderr


# --- every documented command line parses ------------------------------------------------------

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SHELL_BREAKS = {"|", ">", ">>", "2>", "&&", ";", "2>&1"}


def documented_command_lines() -> list[tuple[str, str]]:
    """(where, line) of every `tsm ...` line in the docs' code blocks and inline code, and the --help examples."""
    found = []
    for path in DOCS:
        text = path.read_text(encoding="utf-8")
        for block in re.findall(r"```[^\n]*\n(.*?)```", text, re.S):
            found += [(path.name, line.strip()) for line in block.splitlines()
                      if line.strip().startswith("tsm ") and not re.match(r"tsm \w+: ", line.strip())]  # not a message
        prose = re.sub(r"```.*?```", "", text, flags=re.S)
        found += [(path.name, span) for span in re.findall(r"`(tsm [^`]+)`", prose)]
    for name, sub in build_parser()._subparsers._group_actions[0].choices.items():
        for line in (sub.epilog or "").splitlines():
            if line.strip().startswith("tsm "):
                found.append((f"tsm {name} --help", re.split(r"\s{3,}", line.strip())[0]))
    return found


def as_argv(line: str) -> list[list[str]]:
    """The argument vectors of a documented line: shell operators and comments cut, usage brackets opened,
    COMMAND expanded to every command, a bare command name checked with --help."""
    words = []
    for word in shlex.split(line, comments=True)[1:]:
        if word in SHELL_BREAKS:
            break
        word = word.strip("[]").removesuffix("...")
        if word:  # "tsm run ..." stands for any arguments
            words.append(word)
    if len(words) == 1:  # "`tsm run` recomputes ...": a mention of the command, which must exist
        words.append("--help")
    if "COMMAND" in words:
        commands = build_parser()._subparsers._group_actions[0].choices
        return [[c if w == "COMMAND" else w for w in words] for c in commands]
    return [words]


LINES = documented_command_lines()


def test_the_docs_show_command_lines():
    assert len(LINES) > 30 and {where for where, _ in LINES} >= {"README.md", "pipeline.md", "report.md"}


@pytest.mark.parametrize(("where", "line"), LINES, ids=[f"{w}: {x}" for w, x in LINES])
def test_every_documented_command_line_parses(where, line, capsys):
    for argv in as_argv(line):
        try:
            build_parser().parse_args(argv)
        except SystemExit as exc:
            assert exc.code == 0, f"{where}: `{line}` does not parse: {capsys.readouterr().err.strip()}"


# --- pipes --------------------------------------------------------------------------------------


def test_a_closed_pipe_ends_tsm_ls_quietly(tmp_path):
    from test_store import fake_record

    store = ResultStore(tmp_path / "r.h5")
    with store.writer() as w:
        recs = [fake_record(i) for i in range(300)]
        for rec in recs:
            w.add(rec)
        w.set_study_members("st", [(r["run_id"], "c", 0) for r in recs])
    for argv in (["ls", "--columns", "*", "--format", "csv"], ["show", recs[0]["run_id"], "--json"]):
        proc = subprocess.Popen([TSM, *argv, "--store", str(store.path)], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE)
        proc.stdout.readline()  # what `head -1` does: read a line, then go away
        proc.stdout.close()
        err = proc.stderr.read().decode()
        assert proc.wait(timeout=60) in (0, EXIT_BROKEN_PIPE) and err == "", err
    proc = subprocess.run(f"{TSM} ls --columns '*' --format csv --store {store.path} | head -1", shell=True,
                          capture_output=True, text=True, executable="/bin/bash")
    assert proc.stdout.startswith("run_id,") and proc.stderr == ""
