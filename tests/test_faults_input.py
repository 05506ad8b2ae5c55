"""Bad input gets one clear error (exit code 2, no traceback) and changes nothing in the store.

Every bad spec is given to `tsm run` against a store that already holds runs; the store's files
(names, sizes, inodes, mtimes) must be the same afterwards. Bad store paths are given to `tsm ls`
and `tsm run`. The messages are printed with ``-s`` (the table in the issue-5 note comes from it).
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from tsm_pipeline import ResultStore
from tsm_pipeline.cli import HUGE_RUNS, main
from tsm_pipeline.store import STORE_FORMAT

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from test_store import fake_record  # noqa: E402

BAD_SPECS = {
    # name: (YAML text, a phrase the message must contain)
    "malformed YAML": ("name: x\nbase: {simulation: {t_final: 0.05}\ngrid: {}\n",
                       "line 3, column 1: expected ',' or '}'"),
    "tab indentation": ("name: x\nbase:\n\tsimulation: {}\n", "line 3, column 1"),
    "unknown top-level key": ("name: x\nfoo: 1\n", "foo: Extra inputs are not permitted"),
    "unknown nested key": ("name: x\nbase: {simulation: {t_finall: 0.05}}\n",
                           "simulation.t_finall: Extra inputs are not permitted"),
    "wrong controller kind": ("name: x\nbase: {controller: {kind: pid}}\n",
                              "unknown kind 'pid'; the valid kinds are 'tsm', 'zergeroglu'"),
    "wrong trajectory kind": ("name: x\nbase: {trajectory: {kind: square}}\n",
                              "the valid kinds are 'circle', 'setpoint', 'lemniscate'"),
    "alpha_1 not odd/odd": ("name: x\nbase: {controller: {alpha_1: '2/3'}}\n",
                            "controller.tsm.alpha_1: alpha_1 = 2/3: a and b must be positive odd integers"),
    "alpha_1 below 1/2": ("name: x\nbase: {controller: {alpha_1: '1/3'}}\n", "1/2 < alpha_1 < 1"),
    "alpha_1 = 1": ("name: x\nbase: {controller: {alpha_1: '5/5'}}\n", "1/2 < alpha_1 < 1"),
    "alpha_1 as code": ("name: x\nbase: {controller: {alpha_1: \"__import__('os').getcwd()\"}}\n",
                        "alpha_1 must be written a/b with integers a and b"),
    "epsilon = 0": ("name: x\nbase: {controller: {switching: boundary_layer, epsilon: 0}}\n",
                    "controller.tsm.epsilon: Input should be greater than 0"),
    "epsilon < 0 in a grid": ("name: x\ngrid: {controller.epsilon: [0.1, -1.0]}\n",
                              "controller.epsilon=-1.0: controller.tsm.epsilon: Input should be greater than 0"),
    "negative step": ("name: x\nbase: {simulation: {dt: -1.0e-5}}\n", "simulation.dt: Input should be greater than 0"),
    "step not dividing the period": ("name: x\nbase: {simulation: {dt: 3.0e-5, control_period: 1.0e-4}}\n",
                                     "must divide simulation.control_period"),
    "negative replicates": ("name: x\nreplicates: -1\n", "replicates: Input should be greater than or equal to 1"),
    "X_hat of 2 entries": ("name: x\nbase: {uncertainty: {X_hat: [0.5, 0.28]}}\n",
                           "uncertainty.X_hat has 2 entries; the paper's arm has n = 3 joints, so it needs 3"),
    "q0 of 2 entries": ("name: x\nbase: {robot: {q0: [0.0, 0.0]}}\n", "robot.q0 has 2 entries"),
    "X_hat outside bounds": ("name: x\nbase: {uncertainty: {X_hat: [5.0, 0.28, 0.35]}}\n",
                             "uncertainty.X_hat[0] = 5.0 lies outside [X_lower, X_upper]"),
    "grid path that does not exist": ("name: x\ngrid: {controller.epsilonn: [0.1]}\n",
                                      "path 'controller.epsilonn' does not exist in RunConfig"),
    "grid path of the other branch": ("name: x\nbase: {controller: {kind: zergeroglu}}\n"
                                      "grid: {controller.switching: [unit_vector]}\n",
                                      "controller (kind 'zergeroglu') has no field 'switching'"),
    "empty grid axis": ("name: x\ngrid: {controller.epsilon: []}\n", "grid.controller.epsilon has no values"),
    "empty zip group": ("name: x\nzip: [{}]\n", "zip[0] is empty"),
    "zip of unequal lengths": ("name: x\nzip: [{simulation.dt: [1.0e-4, 1.0e-5], simulation.control_period: "
                               "[1.0e-4]}]\n", "zip[0] paths need equal lengths"),
    "newer schema_version": ("schema_version: 2\nname: x\n", "schema_version 2 is not supported"),
    "older schema_version": ("schema_version: 0\nname: x\n", "nothing to migrate from"),
    "schema_version as text": ("schema_version: '1'\nname: x\n", "schema_version is the text '1', not the number 1: "
                               "write the number without quotes, schema_version: 1"),
    "schema_version true": ("schema_version: true\nname: x\n", "schema_version is true, not a version number: write "
                            "schema_version: 1"),
    "RunConfig schema_version 2": ("name: x\nbase: {schema_version: 2}\n", "schema_version: Input should be 1"),
    "RunConfig schema_version as text": ("name: x\nbase: {schema_version: '1'}\n", "schema_version: Input should be 1 "
                                         "(got '1'): write the number 1 without quotes"),
    "!!python/object/apply tag": ("name: !!python/object/apply:os.system ['touch PWNED']\n",
                                  "Python object tags are never loaded"),
    "!!python/name tag": ("name: x\nbase: !!python/name:os.system\n", "Python object tags are never loaded"),
    "code in a number field": ("name: x\nbase: {controller: {epsilon: \"__import__('os').system('touch PWNED')\"}}\n",
                               "controller.tsm.epsilon: Input should be a valid number"),
    "code in the name": ("name: \"__import__('os')\"\n", "name: String should match pattern"),
    "include ../../etc/passwd": ("name: x\ninclude: ../../etc/passwd\n", "outside the project directory"),
    "include an absolute path": ("name: x\ninclude: /etc/passwd\n", "must be a path relative to the study file"),
    "include a symlink out of the project": ("name: x\ninclude: outside.yaml\n", "outside the project directory"),
    "include a missing file": ("name: x\ninclude: nope.yaml\n", "No such file or directory"),
    "include nothing": ("name: x\ninclude: ''\n", "include is empty: name the shared base file, relative to the study "
                        "file (e.g. include: paper_base.yaml), or leave include out"),
    "include a folder": ("name: x\ninclude: .\n", "include '.' is the folder"),
    "include cycle": ("name: x\ninclude: loop.yaml\n", "include cycle"),
    "duplicate key": ("name: x\nname: y\n", "duplicate key 'name' at line 2"),
    "a list at the top": ("- name: x\n", "must hold a mapping at the top level"),
    "empty file": ("", "name: Field required"),
    "a non-string key": ("name: x\nbase: {1: 2}\n", "Input should be a valid string"),
    "a mapping as a key": ("? base: \n", "line 1: a key must be a plain value, not a mapping"),
    "deeply nested": ("name: x\nbase: " + "[" * 5000 + "]" * 5000 + "\n", "nested too deeply"),
    # non-finite numbers: every float field, in tuples too, wherever the value comes from
    "NaN trajectory centre": ("name: x\nbase: {trajectory: {center: [.nan, 0.4]}}\n",
                              "trajectory.circle.center[0]: Input should be a finite number (got nan)"),
    "infinite lambda_0": ("name: x\nbase: {controller: {lambda_0: .inf}}\n",
                          "controller.tsm.lambda_0: Input should be a finite number (got inf)"),
    "c_prime written inf": ("name: x\nbase: {controller: {c_prime: inf}}\n",
                            "controller.tsm.c_prime: Input should be a finite number (got 'inf')"),
    "NaN omega": ("name: x\nbase: {trajectory: {omega: .nan}}\n", "trajectory.circle.omega: Input should be a finite"),
    "NaN q0": ("name: x\nbase: {robot: {q0: [.nan, 1.5, 0.0]}}\n", "robot.q0[0]: Input should be a finite number"),
    "all-NaN Y_hat": ("name: x\nbase: {controller: {kind: zergeroglu}, uncertainty: {Y_hat: ["
                      + ", ".join([".nan"] * 11) + "]}}\n", "uncertainty.Y_hat[10]: Input should be a finite number"),
    "NaN X_hat": ("name: x\nbase: {uncertainty: {X_hat: [.nan, 0.28, 0.35]}}\n", "uncertainty.X_hat[0]: Input should"),
    "-inf friction": ("name: x\nbase: {uncertainty: {friction: {d1: -.inf}}}\n",
                      "uncertainty.friction.d1: Input should be a finite number"),
    "infinite horizon": ("name: x\nbase: {simulation: {t_final: .inf}}\n",
                         "simulation.t_final: Input should be a finite"),
    "NaN noise std": ("name: x\nbase: {uncertainty: {noise: {kind: white, std: .nan}}}\n",
                      "uncertainty.noise.white.std: Input should be a finite number"),
    "NaN physical mass": ("name: x\nbase: {robot: {dynamics: {kind: physical, masses: [1.0, .nan, 1.0], "
                          "com: [0.2, 0.18, 0.15], inertias: [0.01, 0.01, 0.01]}}}\n",
                          "robot.dynamics.physical.masses[1]: Input should be"),
    "1e400 (overflows to inf)": ("name: x\nbase: {controller: {lambda_1: 1.0e+400}}\n",
                                 "controller.tsm.lambda_1: Input should be a finite number"),
    "NaN in a grid": ("name: x\ngrid: {controller.epsilon: [0.1, .nan]}\n",
                      "controller.epsilon=nan: controller.tsm.epsilon: Input should be a finite number"),
    "inf in a zip": ("name: x\nzip: [{controller.c: [1.3, .inf], controller.c_prime: [0.5, 0.6]}]\n",
                     "controller.c=inf, controller.c_prime=0.6: controller.tsm.c: Input should be a finite number"),
    "NaN in a case": ("name: x\ncases: {a: {controller: {c: .nan}}}\n", "case 'a': controller.tsm.c: Input should be"),
    # typos anywhere in a spec get the closest key
    "typo of a top-level key": ("name: x\ngird: {controller.epsilon: [0.1]}\n",
                                "gird: Extra inputs are not permitted (got {'controller.epsilon': [0.1]}); did you "
                                "mean 'grid'?"),
    "a run section at the top level": ("name: x\ncontroller: {kind: tsm}\n", "'controller' is a section of a run: "
                                       "put it under base:"),
    "typo of a section in base": ("name: x\nbase: {simulatoin: {t_final: 0.05}}\n", "did you mean 'simulation'?"),
    "typo in a case": ("name: x\ncases: {a: {controller: {epsilonn: 0.2}}}\n",
                       "case 'a': controller.tsm.epsilonn: Extra inputs are not permitted (got 0.2); did you mean "
                       "'epsilon'?"),
    "typo in a dotted key of base": ("name: x\nbase: {controller.lamda_0: 3.0}\n", "did you mean 'lambda_0'?"),
    "typo in a nested branch": ("name: x\nbase: {uncertainty: {noise: {kind: white, stdd: 0.1}}}\n",
                                "uncertainty.noise.white.stdd: Extra inputs are not permitted (got 0.1); did you mean "
                                "'std'?"),
    "a field of the other controller": ("name: x\nbase: {controller: {kind: zergeroglu, lambda_0: 3.0}}\n",
                                        "the valid keys here are: Delta, K, alpha"),
    "typo in an included file": ("name: x\ninclude: typo_base.yaml\n", "simulation.t_finall: Extra inputs are not "
                                 "permitted (got 1.0); did you mean 't_final'?"),
    "a delay of the whole run": ("name: x\nbase: {simulation: {t_final: 0.05, control_period: 1.0e-3}, hardware: "
                                 "{delay: 50}, evaluation: {torque_window: [0, 0.05], error_window: [0, 0.05]}}\n",
                                 "hardware.delay = 50 control periods (0.05 s) is not shorter than the run, "
                                 "simulation.t_final = 0.05 s = 50 periods"),
    # the cost guard: a valid spec that would run for hours and fill the disk needs --yes
    "a horizon of 1e5 s": ("name: x\nbase: {simulation: {t_final: 1.0e+5}}\n",
                           "more than the 1 h or 5 GB that run without asking"),
}


@pytest.fixture(scope="module")
def project(tmp_path_factory) -> Path:
    """A project folder (has pyproject.toml) with experiments/ and a store holding two runs."""
    root = tmp_path_factory.mktemp("project")
    (root / "pyproject.toml").write_text("[project]\nname = 'x'\n")
    exp = root / "experiments"
    exp.mkdir()
    outside = tmp_path_factory.mktemp("outside") / "secret.yaml"
    outside.write_text("simulation: {t_final: 0.05}\nmetrics: {torque_window: [0, 0.05], error_window: [0, 0.05]}\n")
    (exp / "outside.yaml").symlink_to(outside)
    (exp / "loop.yaml").write_text("include: loop2.yaml\n")
    (exp / "loop2.yaml").write_text("include: loop.yaml\n")
    (exp / "typo_base.yaml").write_text("simulation: {t_finall: 1.0}\n")
    store = ResultStore(root / "store" / "results.h5")
    with store.writer() as w:
        recs = [fake_record(0), fake_record(1)]
        for rec in recs:
            w.add(rec)
        w.set_study_members("st", [(r["run_id"], "c", 0) for r in recs])
    return root


def snapshot(folder: Path) -> dict[str, tuple]:
    return {str(p.relative_to(folder)): (p.lstat().st_size, p.lstat().st_ino, p.lstat().st_mtime_ns)
            for p in sorted(folder.rglob("*"))}


def run_cli(argv: list[str], capsys) -> tuple[int, str]:
    """Exit code and stderr with the CLI's line wrapping undone."""
    rc = main(argv)
    err = capsys.readouterr().err
    return rc, err.replace("\n  ", " ")


@pytest.mark.parametrize("name", list(BAD_SPECS))
def test_a_bad_spec_is_one_clear_error_and_changes_nothing(name, project, capsys, monkeypatch):
    text, phrase = BAD_SPECS[name]
    spec = project / "experiments" / "bad.yaml"
    spec.write_text(text)
    store = project / "store"
    before = snapshot(store)
    monkeypatch.chdir(project)
    monkeypatch.setattr(sys.stdin, "isatty", lambda: False)  # nobody to answer a confirmation
    rc, err = run_cli(["run", str(spec), "--store", str(store / "results.h5"), "--no-floor"], capsys)
    print(f"\n[{name}] {err.strip()}")
    assert rc == 2
    assert_one_clear_paragraph(err, "run")
    assert phrase in " ".join(err.split()), err  # the CLI wraps long lines
    assert snapshot(store) == before
    assert not (project / "PWNED").exists()


def assert_one_clear_paragraph(err: str, command: str) -> None:
    assert err.startswith(f"tsm {command}: error: "), err
    assert "Traceback" not in err and "unexpected error" not in err and "\n\n" not in err.strip(), err


def test_a_non_finite_number_fails_validate_and_names_the_field(project, capsys):
    spec = project / "experiments" / "nan.yaml"
    spec.write_text("name: x\nbase: {trajectory: {center: [.nan, 0.4]}, controller: {lambda_0: .inf}}\n")
    rc, err = run_cli(["validate", str(spec)], capsys)
    assert rc == 2
    assert "trajectory.circle.center[0]: Input should be a finite number (got nan)" in err
    assert "controller.tsm.lambda_0: Input should be a finite number (got inf)" in err


def test_one_spec_given_twice_is_read_once_and_two_files_of_one_name_are_an_error(project, capsys, monkeypatch):
    monkeypatch.chdir(project)
    spec = project / "experiments" / "twice.yaml"
    spec.write_text("name: twice\nbase: {simulation: {t_final: 0.05}, "
                    "evaluation: {torque_window: [0, 0.05], error_window: [0, 0.05]}}\n")
    out = main(["validate", str(spec), "experiments/twice.yaml", "./experiments/../experiments/twice.yaml"])
    std = capsys.readouterr()
    assert out == 0 and "valid: 1 studies, 1 runs" in std.out
    assert f"experiments/twice.yaml: the same file as {spec}, given again; read once" in std.err
    copy = project / "experiments" / "copy.yaml"
    copy.write_text(spec.read_text())
    rc, err = run_cli(["validate", str(spec), str(copy)], capsys)
    assert rc == 2
    assert_one_clear_paragraph(err, "validate")
    assert (f"study name 'twice' is defined by two files, {spec} and {copy}; a name stands for one study in the "
            "store: rename one of them (name: ...) or give one file only") in err


def test_validate_warns_when_a_metric_window_starts_before_the_first_applied_torque(project, capsys):
    spec = project / "experiments" / "late.yaml"
    spec.write_text("name: late\nbase: {simulation: {t_final: 0.05, control_period: 1.0e-3}, "
                    "evaluation: {torque_window: [0.005, 0.05], error_window: [0.02, 0.05]}}\n"
                    "grid: {hardware.delay: [1, 10, 49]}\n")
    rc, err = run_cli(["validate", str(spec)], capsys)
    assert rc == 0
    assert ("warning: late: hardware.delay = 49 control periods applies no torque before t = 0.049 s, later than the "
            "start of evaluation.torque_window = [0.005, 0.05] s in 2 of 3 runs, so the torque norms include zero "
            "torque from 0.005 s to 0.049 s; start evaluation.torque_window at 0.049 s or later") in err
    assert "evaluation.error_window = [0.02, 0.05] s in 1 of 3 runs, so the error metrics include the arm's motion " \
           "without control from 0.02 s to 0.049 s" in err


def test_yaml_errors_give_line_and_column_with_a_caret(project, capsys):
    spec = project / "experiments" / "bad.yaml"
    spec.write_text("name: x\ngrid: {controller.epsilon: [0.1, 0.2}\n")
    rc, err = run_cli(["validate", str(spec)], capsys)
    assert rc == 2 and "line 2, column 37" in err and "^" in err


def test_a_binary_spec_is_a_clear_error(project, capsys):
    spec = project / "experiments" / "bin.yaml"
    spec.write_bytes(b"\xff\xfe\x00\x01binary")
    rc, err = run_cli(["validate", str(spec)], capsys)
    print(f"\n[binary file] {err.strip()}")
    assert rc == 2 and "is not a UTF-8 text file" in err


def test_a_spec_path_that_is_a_directory_or_missing(project, capsys):
    rc, err = run_cli(["validate", str(project / "experiments")], capsys)
    assert rc == 2 and "is a directory, not a study file" in err
    rc, err = run_cli(["validate", str(project / "experiments" / "none.yaml")], capsys)
    assert rc == 2 and "cannot read" in err and "No such file or directory" in err


def test_no_field_is_evaluated_and_where_rejects_dunders(project, capsys, monkeypatch):
    monkeypatch.chdir(project)
    spec = project / "experiments" / "code.yaml"
    spec.write_text("name: code\ndescription: \"__import__('os').system('touch PWNED')\"\n"
                    "base: {simulation: {t_final: 0.05}, "
                    "evaluation: {torque_window: [0, 0.05], error_window: [0, 0.05]}}\ncases: {\"a\": {}}\n")
    assert main(["validate", str(spec)]) == 0  # a description is only text
    assert not (project / "PWNED").exists()
    store = str(project / "store" / "results.h5")
    for where in ("status.__class__.__init__.__globals__", "@pd", "__import__('os').system('touch PWNED')"):
        rc, err = run_cli(["ls", "--store", store, "--where", where], capsys)
        assert rc == 2 and "not allowed" in err, err
    assert not (project / "PWNED").exists()


def huge_spec(project: Path) -> Path:
    spec = project / "experiments" / "huge.yaml"
    eps = [round(0.001 * (i + 1), 3) for i in range(101)]
    cs = [round(1.1 + 0.001 * i, 3) for i in range(100)]
    spec.write_text(f"name: huge\nbase: {{simulation: {{t_final: 0.05}}, "
                    f"evaluation: {{torque_window: [0, 0.05], error_window: [0, 0.05]}}}}"
                    f"\ngrid: {{controller.epsilon: {eps}, "
                    f"controller.c: {cs}}}\n")
    return spec


@pytest.mark.slow
def test_more_than_1e4_runs_need_yes_or_a_confirmation(project, capsys, monkeypatch):
    spec = huge_spec(project)
    store = project / "store"
    before = snapshot(store)
    monkeypatch.setattr(sys.stdin, "isatty", lambda: False)
    rc, err = run_cli(["run", str(spec), "--store", str(store / "results.h5")], capsys)
    print(f"\n[huge grid, no TTY] {err.strip()}")
    assert rc == 2 and f"10100 runs would be computed (more than {HUGE_RUNS})" in err and "--yes" in err
    monkeypatch.setattr(sys.stdin, "isatty", lambda: True)
    monkeypatch.setattr("builtins.input", lambda prompt: "n")
    rc, err = run_cli(["run", str(spec), "--store", str(store / "results.h5")], capsys)
    assert rc == 0 and "nothing done" in err
    assert snapshot(store) == before


def test_the_cost_estimate_follows_the_step_count_and_the_recording_size():
    from tsm_pipeline.config.schemas import RunConfig
    from tsm_pipeline.pipeline.cost import BYTES_PER_SAMPLE, SECONDS_PER_RUN, SECONDS_PER_STEP, estimate

    typo = RunConfig.model_validate({"simulation": {"t_final": 1e5}})  # 1e10 control steps, 1e8 samples
    fine = RunConfig.model_validate({"simulation": {"t_final": 9.0, "dt": 1e-6}})  # 9e5 steps of 10 substeps
    cost = estimate([typo], jobs=2)
    assert cost.seconds == pytest.approx(1e10 * SECONDS_PER_STEP + SECONDS_PER_RUN)  # one run: no sharing
    assert cost.bytes == (1e8 + 1) * BYTES_PER_SAMPLE and cost.too_big
    paper = estimate([fine] * 4, jobs=2)
    assert paper.seconds == pytest.approx(2 * (9e6 * SECONDS_PER_STEP + SECONDS_PER_RUN)) and not paper.too_big


# --- bad store paths -------------------------------------------------------------------------


def _other_program(path: Path) -> None:
    rng = np.random.default_rng(5)
    with h5py.File(path, "w") as f:
        for i in range(5):
            f.create_dataset(f"group{i}/data", data=rng.normal(size=(10, 3)))
        f.attrs["creator"] = "some other program"


def _format(n: int):
    def make(path: Path) -> None:
        with h5py.File(path, "w") as f:
            f.attrs["format"] = n
            f.attrs["generation"] = 1
    return make


BAD_STORES = {
    "a directory": (lambda p: p.mkdir(), "is a directory, not a store file"),
    "a text file": (lambda p: p.write_text("not hdf5\n"), "is not an HDF5 file"),
    "an empty file": (lambda p: p.write_bytes(b""), "is not an HDF5 file"),
    "HDF5 from another program": (_other_program, "is an HDF5 file but not a tsm result store"),
    "a newer store format": (_format(STORE_FORMAT + 1),
                             f"newer than the format {STORE_FORMAT} this tsm-pipeline reads"),
    "an older store format": (_format(1), "written by an older tsm-pipeline; move it aside and run `tsm run ...` "
                                          "again (run ids are unchanged)"),
    "a dangling symlink": (lambda p: p.symlink_to(p.with_name("gone.h5")), "symbolic link to a missing file"),
}


@pytest.mark.parametrize("name", list(BAD_STORES))
def test_a_bad_store_path_is_a_clear_error_and_is_left_alone(name, tmp_path, capsys):
    make, phrase = BAD_STORES[name]
    spec = tmp_path / "s.yaml"
    spec.write_text("name: s\nbase: {simulation: {t_final: 0.05}, "
                    "evaluation: {torque_window: [0, 0.05], error_window: [0, 0.05]}}\n")
    folder = tmp_path / "st"
    folder.mkdir()
    path = folder / "results.h5"
    make(path)
    before = snapshot(folder)
    for argv in (["ls", "--store", str(path)], ["run", str(spec), "--store", str(path), "--no-floor"],
                 ["show", "abc", "--store", str(path)]):
        rc, err = run_cli(argv, capsys)
        if argv[0] == "run":
            print(f"\n[store: {name}] {err.strip()}")
        assert rc == 2, err
        assert phrase in " ".join(err.split()) and "Traceback" not in err and "unexpected" not in err, err
    assert snapshot(folder) == before  # not even a lock file


def test_an_unreadable_store_is_a_clear_error(tmp_path, capsys, monkeypatch):
    store = ResultStore(tmp_path / "r.h5")
    with store.writer() as w:
        w.add(fake_record(0))
    if os.geteuid() == 0:  # root reads any file: make the check see what a normal user would
        real = os.access
        monkeypatch.setattr(os, "access", lambda p, mode, **kw: False if str(p) == str(store.path) else real(p, mode))
    else:
        store.path.chmod(0)
    rc, err = run_cli(["ls", "--store", str(store.path)], capsys)
    print(f"\n[store: unreadable] {err.strip()}")
    assert rc == 2 and "permission denied" in err


def test_a_store_folder_that_cannot_be_created_is_a_clear_error(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    spec = tmp_path / "s.yaml"
    spec.write_text("name: s\nbase: {simulation: {t_final: 0.05}, "
                    "evaluation: {torque_window: [0, 0.05], error_window: [0, 0.05]}}\n")
    rc, err = run_cli(["run", str(spec), "--store", str(blocker / "results.h5"), "--no-floor"], capsys)
    print(f"\n[store under a file] {err.strip()}")
    assert rc == 2 and "cannot create the store lock file" in err and "unexpected" not in err


# --- bad arguments of the Python API ------------------------------------------------------------


@pytest.mark.parametrize("series, message", [
    (("tau",), "timeseries: unknown series 'tau'; the series are t, q, qd, v, e, e_hat, s, A, v_peak, cum, v_cmd"),
    (("e", "ee"), "unknown series 'ee' (did you mean 'e' for 'ee'?)"),
    (("q", "e1"), "unknown series 'e1' ('e1' is a column of the series 'e')"),
])
def test_timeseries_of_an_unknown_series_names_the_series(series, message, project):
    store = ResultStore(project / "store" / "results.h5")
    rid = fake_record(0)["run_id"]
    for ids in (rid, [rid]):  # one run, and the long form of several
        with pytest.raises(ValueError, match=re.escape(message)):
            store.timeseries(ids, series=series)
    assert list(store.timeseries(rid, series="v_peak").columns) == ["v_peak"]  # one name, not its letters


# --- bad command lines: unknown names get the closest ones, the store is left alone -------------

def _typo(run_id: str) -> str:
    """The first 8 characters of ``run_id`` with the fourth changed: a mistyped id."""
    head = run_id[:8]
    return head[:3] + ("0" if head[3] != "0" else "1") + head[4:]


BAD_COMMANDS = {
    # name: (argv with {store} {spec} {id} {typo} {out} placeholders, a phrase the message must contain)
    "a mistyped store path": (["ls", "--store", "{store}x"], "no result store at"),
    "a store path next to a store": (["ls", "--store", "{folder}/result.h5"], "Did you mean"),
    "show on a missing store": (["show", "abc", "--store", "/typo.h5"], "no result store at /typo.h5"),
    "report of a missing store": (["report", "--store", "/typo.h5"], "no result store at /typo.h5"),
    "gc of a missing store": (["gc", "--store", "/typo.h5"], "no result store at /typo.h5"),
    "ls of an unknown study": (["ls", "--study", "sst"], "no study 'sst' in {store}. Did you mean 'st'?"),
    "ls of an unknown case": (["ls", "--case", "cc"], "no case 'cc'"),
    "report of an unknown study": (["report", "my_gainz", "--out", "{out}"], "no study 'my_gainz'"),
    "a typo in a --where column": (["ls", "--where", "controller.lamda_0 > 50"],
                                   "no column 'controller.lamda_0' in the index (did you mean 'controller.lambda_0'"),
    "a section in --where": (["ls", "--where", "controller > 1"], "it is a section; its columns include"),
    "a --where that does not parse": (["ls", "--where", "status =="], "not a valid pandas query"),
    "an unknown --columns pattern": (["ls", "--columns", "nope*"], "no column matches 'nope*'"),
    "show of an unknown run id": (["show", "zzzz"], "no run id starts with 'zzzz'"),
    "show of a mistyped run id": (["show", "{typo}"], "Did you mean '{id}'"),
    "rm of a mistyped run id": (["rm", "{typo}", "--yes"], "Did you mean '{id}'"),
    "rm of an unknown study": (["rm", "--study", "sst", "--yes"], "no study 'sst'"),
    "rm without confirmation": (["rm", "{id}"], "add --yes to confirm"),
    "rm of nothing": (["rm"], "give the run ids to remove, or --study NAME"),
    "rm --with-runs without a study": (["rm", "{id}", "--with-runs", "--yes"], "--with-runs goes with --study"),
    "dask without a scheduler": (["run", "{spec}", "--executor", "dask"], "needs --scheduler ADDRESS"),
}


@pytest.mark.parametrize("name", list(BAD_COMMANDS))
def test_a_bad_command_line_is_one_clear_error_and_changes_nothing(name, project, capsys, monkeypatch, tmp_path):
    argv, phrase = BAD_COMMANDS[name]
    folder = project / "store"
    rid = fake_record(0)["run_id"]
    spec = project / "experiments" / "ok.yaml"
    spec.write_text("name: ok\nbase: {simulation: {t_final: 0.05}, evaluation: {torque_window: [0, 0.05], "
                    "error_window: [0, 0.05]}}\n")
    fill = {"store": str(folder / "results.h5"), "folder": str(folder), "spec": str(spec), "id": rid,
            "typo": _typo(rid), "out": str(tmp_path / "report")}
    argv = [a.format(**fill) for a in argv]
    if argv[0] not in ("run",) and "--store" not in argv:
        argv += ["--store", fill["store"]]
    monkeypatch.setattr(sys.stdin, "isatty", lambda: False)
    before = snapshot(folder)
    rc, err = run_cli(argv, capsys)
    print(f"\n[{name}] {err.strip()}")
    assert rc == 2
    assert_one_clear_paragraph(err, argv[0])
    assert phrase.format(**fill) in " ".join(err.split()), err
    assert snapshot(folder) == before
    assert not (tmp_path / "report").exists()


def _read_only(out: Path, monkeypatch) -> None:
    out.mkdir()
    if os.geteuid() == 0:  # root writes anywhere: make the check see what a normal user would
        real = os.access
        monkeypatch.setattr(os, "access", lambda p, mode, **kw: False if Path(p) == out else real(p, mode, **kw))
    else:
        out.chmod(0o555)


BAD_OUTS = {
    # name: (make the folder's path bad, a phrase of the message)
    "a file": (lambda out, mp: out.write_text("x"), "--out {out} is a file, not a folder: the report writes "
               "index.html, index.md and figures/ into a folder; give a folder, e.g. --out {out}_report"),
    "a folder under a file": (lambda out, mp: out.write_text("x"), "--out {out}/sub: {out} is a file, so no folder "
                              "can be made inside it"),
    "a dangling symlink": (lambda out, mp: out.symlink_to(out.with_name("gone")),
                           "--out {out} is a symbolic link to a missing folder"),
    "a read-only folder": (_read_only, "--out {out}: the folder is not writable (permission denied): give a folder "
                           "you can write to"),
}


@pytest.mark.parametrize("name", list(BAD_OUTS))
def test_a_report_folder_that_cannot_hold_a_report_is_a_clear_error(name, project, tmp_path, capsys, monkeypatch):
    make, phrase = BAD_OUTS[name]
    out = tmp_path / "out"
    make(out, monkeypatch)
    target = out / "sub" if name == "a folder under a file" else out
    before = snapshot(tmp_path)
    rc, err = run_cli(["report", "--store", str(project / "store" / "results.h5"), "--out", str(target)], capsys)
    print(f"\n[report --out {name}] {err.strip()}")
    assert rc == 2
    assert_one_clear_paragraph(err, "report")
    assert phrase.format(out=out) in " ".join(err.split()), err
    assert snapshot(tmp_path) == before


def test_a_missing_report_folder_is_created_with_its_parents(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no store yet: the report lists the command of each study
    out = tmp_path / "a" / "b" / "report"
    assert main(["report", "--out", str(out)]) == 0
    assert (out / "index.html").is_file()


def test_a_report_folder_that_fills_up_is_a_clear_error(project, tmp_path, capsys, monkeypatch):
    import errno

    out = tmp_path / "report"

    def full(store, folder, *args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(folder / "figures" / "fig.png"))

    monkeypatch.setattr("tsm_pipeline.report.build_report", full)
    rc, err = run_cli(["report", "--store", str(project / "store" / "results.h5"), "--out", str(out)], capsys)
    assert rc == 2
    assert_one_clear_paragraph(err, "report")
    assert f"--out {out}: cannot write {out}/figures/fig.png: No space left on device" in " ".join(err.split())


ROWS = "give a whole number >= 1; leave --limit out for every row"
WAIT = "give a number of seconds >= 0, or --wait alone to wait without limit"
BAD_ARGUMENTS = {
    # name: (argv with placeholders as above, what follows "tsm COMMAND: error: argument " in argparse's message)
    "ls --limit -1": (["ls", "--limit", "-1"], f"--limit: '-1' is not a valid number of rows: {ROWS}"),
    "ls --limit 0": (["ls", "--limit", "0"], f"--limit: '0' is not a valid number of rows: {ROWS}"),
    "run --wait -3": (["run", "{spec}", "--wait", "-3"], f"--wait: '-3' is not a valid time to wait: {WAIT}"),
    "run --wait nan": (["run", "{spec}", "--wait", "nan"], f"--wait: 'nan' is not a valid time to wait: {WAIT}"),
    "rm --wait -1": (["rm", "{id}", "--yes", "--wait", "-1"], f"--wait: '-1' is not a valid time to wait: {WAIT}"),
    "gc --wait -1": (["gc", "--wait", "-1"], f"--wait: '-1' is not a valid time to wait: {WAIT}"),
    "run with no worker": (["run", "{spec}", "--jobs", "0"],
                           "--jobs/-j: '0' is not a valid number of processes: give a whole number >= 1"),
    "report with no process": (["report", "--jobs", "-2", "--out", "{out}"],
                               "--jobs/-j: '-2' is not a valid number of processes: give a whole number >= 1"),
    "run committing never": (["run", "{spec}", "--commit-every", "0"],
                             "--commit-every: '0' is not a valid commit interval: give a number of seconds > 0"),
    "run --commit-every nan": (["run", "{spec}", "--commit-every", "nan"],
                               "--commit-every: 'nan' is not a valid commit interval: give a number of seconds > 0"),
    "run --sample -1": (["run", "{spec}", "--sample", "-1"], "--sample: '-1' is not a valid sample number: give a "
                                                             "whole number >= 0 (samples are numbered from 0)"),
    "an empty --store": (["ls", "--store", ""], "--store: an empty store path: give the store file, e.g. --store "
                                                "store/results.h5 (the default)"),
    "run into an empty --store": (["run", "{spec}", "--store", ""], "--store: an empty store path"),
    "an empty spec path": (["validate", ""], "SPEC: an empty study file path: give a YAML file, e.g. "
                                             "experiments/exp1.yaml"),
    "an empty run id to show": (["show", ""], "RUN_ID: an empty run id: give a run id or a unique prefix of one"),
    "an empty run id to rm": (["rm", "", "--yes"], "RUN_ID: an empty run id"),
    "an empty --out": (["report", "--out", ""], "--out: an empty report folder: give a folder, e.g. --out reports "
                                                "(the default)"),
}


@pytest.mark.parametrize("name", list(BAD_ARGUMENTS))
def test_a_bad_argument_is_rejected_by_the_parser_and_changes_nothing(name, project, capsys, monkeypatch, tmp_path):
    argv, phrase = BAD_ARGUMENTS[name]
    folder = project / "store"
    spec = project / "experiments" / "ok.yaml"
    spec.write_text("name: ok\nbase: {simulation: {t_final: 0.05}, evaluation: {torque_window: [0, 0.05], "
                    "error_window: [0, 0.05]}}\n")
    fill = {"spec": str(spec), "id": fake_record(0)["run_id"], "out": str(tmp_path / "report")}
    argv = [a.format(**fill) for a in argv]
    if "--store" not in argv:
        argv += ["--store", str(folder / "results.h5")]
    monkeypatch.chdir(tmp_path)  # an empty --out or --store would mean this folder
    before = snapshot(folder)
    with pytest.raises(SystemExit) as info:
        main(argv)
    err = capsys.readouterr().err
    print(f"\n[{name}] {err.strip().splitlines()[-1]}")
    assert info.value.code == 2 and "Traceback" not in err
    assert err.strip().splitlines()[-1].startswith(f"tsm {argv[0]}: error: argument {phrase}"), err
    assert snapshot(folder) == before
    assert list(tmp_path.iterdir()) == []


def test_an_empty_store_path_is_an_error_in_python_too():
    from tsm_pipeline.store import StoreError

    with pytest.raises(StoreError, match="an empty result store path: give the store file, e.g. store/results.h5"):
        ResultStore(" ")


def test_rm_of_an_empty_run_id_does_not_remove_the_only_run(tmp_path, capsys):
    store = ResultStore(tmp_path / "one.h5")
    with store.writer() as w:
        w.add(fake_record(0))
    with pytest.raises(SystemExit):
        main(["rm", "", "--yes", "--store", str(store.path)])  # '' is a prefix of every id
    assert store.run_ids() == [fake_record(0)["run_id"]]


def test_at_least_60_bad_inputs_are_tested():
    # + the binary, directory, missing, YAML caret
    shown = len(BAD_SPECS) + len(BAD_STORES) + len(BAD_COMMANDS) + len(BAD_ARGUMENTS) + len(BAD_OUTS) + 5
    print(f"\n{len(BAD_SPECS)} bad specs, {len(BAD_STORES)} bad stores, {len(BAD_COMMANDS)} bad command lines, "
          f"{len(BAD_ARGUMENTS)} bad arguments")
    assert shown >= 60
