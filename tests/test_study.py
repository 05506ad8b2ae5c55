"""Studies: expansion (grid, zip, cases, replicates), validation errors that name the field, run ids."""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Literal

import pandas as pd
import pytest
from pydantic import ValidationError

from tsm_pipeline.config.identity import (
    _ADDED_FIELDS,
    _RENAMED_FIELDS,
    _V1_FIELDS,
    added_fields,
    canonical_json,
    hashed_whole,
    run_id,
    v1_path,
)
from tsm_pipeline.config.schemas import RunConfig, Simulation, Spec, TSMController
from tsm_pipeline.pipeline.study import (
    Study,
    StudyError,
    check_path,
    expand_specs,
    load_study,
    read_yaml,
    replicate_seed,
    schema_paths,
)

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"
SHORT = {"simulation": {"t_final": 0.05}, "evaluation": {"torque_window": [0, 0.05], "error_window": [0, 0.05]}}


def study(**kw) -> Study:
    return Study(name=kw.pop("name", "s"), **kw)


def errors_of(**kw) -> str:
    with pytest.raises((StudyError, ValidationError)) as info:
        study(**kw).expand()
    return str(info.value)


# --- expansion -------------------------------------------------------------------------------


def test_grid_size_is_the_product_of_axes_cases_and_replicates():
    s = study(base=SHORT, grid={"controller.epsilon": [0.1, 1.0, 10.0], "controller.c": [1.3, 1.46]},
              cases={"a": {}, "b": {"controller.switching": "boundary_layer"}}, replicates=2)
    runs = s.expand()
    assert s.size == len(runs) == 3 * 2 * 2 * 2
    assert len({r.run_id for r in runs}) == len(runs)
    combos = {(r.case, r.config.controller.epsilon, r.config.controller.c) for r in runs}
    assert len(combos) == 12


def test_zip_varies_its_paths_together():
    dts = [1e-4, 2e-5, 1e-5]
    s = study(base=SHORT, zip=[{"simulation.dt": dts, "simulation.control_period": dts}],
              grid={"controller.epsilon": [0.1, 1.0]})
    runs = s.expand()
    assert len(runs) == 6
    assert all(r.config.simulation.dt == r.config.simulation.control_period for r in runs)
    assert sorted({r.config.simulation.dt for r in runs}) == sorted(dts)


def test_zip_paths_need_equal_lengths():
    with pytest.raises(ValidationError, match=r"zip\[0\] paths need equal lengths"):
        study(zip=[{"simulation.dt": [1e-4, 1e-5], "simulation.control_period": [1e-4]}])


def test_a_path_varied_twice_is_an_error():
    with pytest.raises(ValidationError, match="varied twice"):
        study(grid={"simulation.dt": [1e-5]}, zip=[{"simulation.dt": [1e-5]}])


def test_cases_override_base_and_a_new_kind_replaces_the_section():
    s = study(base={"controller": {"kind": "tsm", "switching": "boundary_layer", "epsilon": 0.5}},
              cases={"tsm": {}, "no-A": {"controller": {"objective": False}},
                     "zerg": {"controller": {"kind": "zergeroglu"}}})
    by_case = {r.case: r.config.controller for r in s.expand()}
    assert by_case["tsm"].switching == "boundary_layer" and by_case["tsm"].epsilon == 0.5
    assert by_case["no-A"].objective is False and by_case["no-A"].epsilon == 0.5
    # the Zergeroglu controller gets its own defaults, not the TSM epsilon of the base
    assert by_case["zerg"].kind == "zergeroglu" and by_case["zerg"].epsilon_R == 0.01


def test_base_without_kind_uses_the_default_branch_when_a_case_switches():
    s = study(base={"controller": {"epsilon": 0.5}}, cases={"z": {"controller.kind": "zergeroglu"}})
    (run,) = s.expand()
    assert run.config.controller.kind == "zergeroglu" and run.config.controller.epsilon_R == 0.01


def test_dotted_keys_in_base_and_cases():
    s = study(base={"simulation.t_final": 0.05, "controller.switching": "boundary_layer",
                    "evaluation.torque_window": [0, 0.05], "evaluation.error_window": [0, 0.05]},
              cases={"eps": {"controller.epsilon": 0.3}})
    (run,) = s.expand()
    assert run.config.simulation.t_final == 0.05
    assert run.config.controller.switching == "boundary_layer" and run.config.controller.epsilon == 0.3


def test_no_cases_gives_one_base_case():
    (run,) = study().expand()
    assert run.case == "base" and run.config == RunConfig()


def test_replicate_seeds_are_deterministic_and_distinct():
    s = study(base={"uncertainty.noise": {"kind": "white", "std": 1e-4}}, replicates=5, seed=7,
              cases={"a": {}, "b": {"controller.switching": "boundary_layer"}})
    first, second = s.expand(), s.expand()
    assert [r.run_id for r in first] == [r.run_id for r in second]
    seeds = [r.config.simulation.seed for r in first if r.case == "a"]
    assert len(set(seeds)) == 5
    assert seeds == [replicate_seed(7, i) for i in range(5)]
    # every case sees the same noise paths (common random numbers)
    assert seeds == [r.config.simulation.seed for r in first if r.case == "b"]
    other = study(base={"uncertainty.noise": {"kind": "white", "std": 1e-4}}, replicates=5, seed=8).expand()
    assert not set(seeds) & {r.config.simulation.seed for r in other}


def test_replicate_seed_is_a_pinned_function():
    assert replicate_seed(0, 0) == replicate_seed(0, 0)
    assert replicate_seed(20261213, 3) == 1185236061  # sha256-derived; pinned so seeds never drift


def test_replicates_and_a_seed_axis_conflict():
    with pytest.raises(ValidationError, match="simulation.seed is varied by replicates"):
        study(grid={"simulation.seed": [1, 2]}, replicates=2)


# --- paths and validation --------------------------------------------------------------------


def test_unknown_grid_path_is_an_error_naming_it():
    with pytest.raises(ValidationError) as info:
        study(grid={"controller.epsilonn": [0.1]})
    assert "'controller.epsilonn'" in str(info.value) and "Did you mean 'epsilon'" in str(info.value)
    with pytest.raises(ValidationError, match="'simulation.dtt'"):
        study(zip=[{"simulation.dtt": [1e-5]}])
    with pytest.raises(ValidationError, match=r"simulation\.dt is a value, not a section"):
        study(grid={"simulation.dt.x": [1]})


def test_a_path_of_another_union_branch_is_an_error_naming_branch_and_case():
    msg = errors_of(grid={"controller.switching": ["boundary_layer"]},
                    cases={"eq4.5": {"controller": {"kind": "zergeroglu"}}, "tsm": {}})
    assert "case 'eq4.5'" in msg and "'controller.switching'" in msg and "kind 'zergeroglu'" in msg
    assert "case 'tsm'" not in msg


def test_check_path_follows_discriminated_branches():
    check_path("controller.epsilon", {"controller": {"kind": "tsm"}})
    check_path("controller.r_sign", {"controller": {"kind": "zergeroglu"}})
    check_path("uncertainty.noise.std")  # exists in the white branch
    with pytest.raises(StudyError, match="kind 'none'"):
        check_path("uncertainty.noise.std", {})
    with pytest.raises(StudyError, match="kind 'tsm'"):
        check_path("controller.r_sign", {})


@pytest.mark.parametrize(
    ("override", "field"),
    [
        ({"controller.alpha_1": "4/5"}, "alpha_1"),  # a must be odd
        ({"controller.alpha_1": "3/7"}, "alpha_1"),  # b < 2a
        ({"controller.alpha_1": "5/3"}, "alpha_1"),  # a < b
        ({"controller": {"switching": "boundary_layer", "epsilon": 0.0}}, "controller.tsm.epsilon"),
        ({"controller": {"kind": "zergeroglu", "epsilon_R": -1.0}}, "controller.zergeroglu.epsilon_R"),
        ({"simulation": {"dt": 3e-6, "control_period": 1e-5}}, "simulation.dt"),
        ({"simulation": {"record_period": 1.5e-5}}, "simulation.record_period"),
        ({"uncertainty.X_hat": [0.6, 0.28, 0.35]}, "uncertainty.X_hat[0]"),
        ({"robot.X": [0.4, 0.2, 0.3]}, "robot.X[1]"),
        ({"uncertainty.X_hat": [0.5, 0.28]}, "uncertainty.X_hat"),
        ({"robot.q0": [0.0, 0.0, 0.0, 0.0]}, "robot.q0"),
        ({"objective.K_A": [0.05, 0.05]}, "objective.K_A"),
        ({"uncertainty.Y_hat": [1.0] * 5}, "uncertainty.Y_hat"),
        ({"controller.epsilonn": 0.1}, "controller.tsm.epsilonn"),  # a typo in a case or base
        ({"controller.kind": "pid"}, "controller"),
    ],
)
def test_every_rule_gives_an_error_naming_study_case_and_field(override, field):
    msg = errors_of(name="rules", cases={"the-case": override})
    assert "study 'rules'" in msg and "case 'the-case'" in msg
    assert field in msg, msg


def test_all_invalid_runs_are_reported_together():
    msg = errors_of(grid={"controller.epsilon": [-1.0, 0.1, -2.0]})
    assert "2 invalid run(s)" in msg and "controller.epsilon=-1.0" in msg and "controller.epsilon=-2.0" in msg


def test_unknown_study_key_fails():
    with pytest.raises(ValidationError, match="Extra inputs are not permitted"):
        Study(name="s", grids={})


# --- YAML and include ------------------------------------------------------------------------


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_include_is_resolved_relative_to_the_spec(tmp_path):
    write(tmp_path / "pyproject.toml", "")
    write(tmp_path / "shared" / "base.yaml", "simulation: {t_final: 0.05}\ncontroller: {switching: boundary_layer}\n"
          "evaluation: {torque_window: [0, 0.05], error_window: [0, 0.05]}\n")
    spec = write(tmp_path / "exp" / "s.yaml",
                 "name: s\ninclude: ../shared/base.yaml\nbase: {controller.epsilon: 0.2}\n")
    (run,) = load_study(spec).expand()
    assert run.config.simulation.t_final == 0.05
    assert run.config.controller.switching == "boundary_layer" and run.config.controller.epsilon == 0.2


def test_include_must_stay_inside_the_project(tmp_path):
    write(tmp_path / "outside.yaml", "simulation: {t_final: 0.05}\n")
    write(tmp_path / "proj" / "pyproject.toml", "")
    spec = write(tmp_path / "proj" / "s.yaml", "name: s\ninclude: ../outside.yaml\n")
    with pytest.raises(StudyError, match="outside the project directory"):
        load_study(spec).expand()
    spec = write(tmp_path / "proj" / "t.yaml", f"name: t\ninclude: {tmp_path / 'outside.yaml'}\n")
    with pytest.raises(StudyError, match="must be a path relative"):
        load_study(spec).expand()


def test_include_cycles_and_missing_files_are_errors(tmp_path):
    write(tmp_path / "pyproject.toml", "")
    write(tmp_path / "a.yaml", "include: b.yaml\n")
    write(tmp_path / "b.yaml", "include: a.yaml\n")
    with pytest.raises(StudyError, match="include cycle"):
        load_study(write(tmp_path / "s.yaml", "name: s\ninclude: a.yaml\n")).expand()
    with pytest.raises(StudyError, match="cannot read"):
        load_study(write(tmp_path / "t.yaml", "name: t\ninclude: nope.yaml\n")).expand()


def test_yaml_reads_exponents_as_floats_and_rejects_duplicate_keys(tmp_path):
    assert read_yaml(write(tmp_path / "a.yaml", "x: 1e-3\ny: 1.0e-3\nz: 3/5\n")) == {"x": 1e-3, "y": 1e-3, "z": "3/5"}
    with pytest.raises(StudyError, match="duplicate key 'grid'"):
        read_yaml(write(tmp_path / "b.yaml", "grid: {}\ngrid: {}\n"))


def test_a_bad_study_file_names_the_file_and_field(tmp_path):
    with pytest.raises(StudyError, match=r"s\.yaml is not a valid study:\n  - replicates: Input should be greater"):
        load_study(write(tmp_path / "s.yaml", "name: s\nreplicates: 0\n"))


def test_paper_base_is_exactly_the_default_run_config():
    data = read_yaml(EXPERIMENTS / "paper_base.yaml")
    assert RunConfig.model_validate(data) == RunConfig()


def test_shipped_experiments_validate_and_cover_the_issue():
    studies, runs = expand_specs(sorted(EXPERIMENTS.glob("*.yaml")))
    names = {s.name for s in studies}
    assert {"exp1", "exp2", "exp3", "ablation_objective", "ablation_epsilon", "ablation_noise", "step_size",
            "as_printed"} <= names
    by = {name: [r for r in runs if r.study == name] for name in names}
    eps = sorted({r.config.controller.epsilon for r in by["ablation_epsilon"]})
    assert math.log10(eps[-1] / eps[0]) >= 5
    noise = by["ablation_noise"]
    assert len({r.config.uncertainty.noise.std for r in noise}) >= 5
    per_level = {(r.case, r.config.uncertainty.noise.std) for r in noise}
    assert all(sum((r.case, r.config.uncertainty.noise.std) == k for r in noise) >= 5 for k in per_level)
    steps = by["step_size"]
    assert min(r.config.simulation.dt for r in steps) <= 1e-6 and max(r.config.simulation.dt for r in steps) >= 1e-3
    assert len({r.case for r in steps}) == 5
    obj = by["ablation_objective"]
    assert len({r.config.uncertainty.X_hat for r in obj}) >= 4
    with_a = {isinstance(r.config.controller, TSMController) and r.config.controller.objective for r in obj}
    assert with_a == {True, False}
    assert all(re.match(r"^eq\d", r.case) for r in runs if r.study in ("exp1", "exp2", "exp3"))


# --- run ids ---------------------------------------------------------------------------------


def test_default_run_id_is_pinned():
    """The id of the paper's setting. If this changes, every stored run is orphaned: only a changed
    default (a different run) or a new id scheme should ever do that."""
    assert run_id(RunConfig()) == "686b71bd63e5ae94"


def test_baseline_run_ids_are_pinned_across_the_epsilon_R_rename():
    """Ids computed before the baseline's epsilon became epsilon_R (issue 8): the rename registry keeps them."""
    assert run_id(RunConfig.model_validate({"controller": {"kind": "zergeroglu"}})) == "b8b986fb3f33f745"
    assert run_id(RunConfig.model_validate({"controller": {"kind": "zergeroglu", "epsilon_R": 0.05}})) == \
        "d799b4fcf197292f"
    noisy = {"controller": {"kind": "zergeroglu", "velocities": "differentiator"},
             "uncertainty": {"noise": {"kind": "white", "std": 1e-4}}}
    assert run_id(RunConfig.model_validate(noisy)) == "646444e1da3e3502"


def test_a_renamed_field_is_hashed_under_its_version_one_name():
    cfg = RunConfig.model_validate({"controller": {"kind": "zergeroglu", "epsilon_R": 0.05}})
    text = canonical_json(cfg)
    assert '"epsilon":0.05' in text and "epsilon_R" not in text
    # a rename maps today's path to a version-1 field, or renames a field added later (registered under today's name)
    assert all(old in _V1_FIELDS or new in added_fields() for new, old in _RENAMED_FIELDS.items())
    assert not set(_RENAMED_FIELDS) & _V1_FIELDS


def test_the_metric_windows_moved_to_evaluation_and_kept_their_ids(tmp_path):
    """issue 20: the section metrics is evaluation (index columns apart from the results); a run's id is the one it
    had under the old name, a spec with the old name is an error that names the fix, and a store written with the
    old names reads under the new ones."""
    windows = {"torque_window": [0.5, 3.0], "error_window": [1.5, 3.0], "settling_threshold": 2e-3}
    cfg = RunConfig.model_validate({"simulation": {"t_final": 3.0}, "evaluation": windows})
    assert run_id(cfg) == "07502a83a71646a9"  # computed before the rename, with metrics: of the same windows
    assert '"metrics":{"error_window":[1.5,3.0],"settling_threshold":0.002,"torque_window":[0.5,3.0]}' in \
        canonical_json(cfg)
    with pytest.raises(ValidationError, match="rename metrics: to evaluation:"):
        RunConfig.model_validate({"metrics": windows})
    from tsm_pipeline.config.schemas import upgrade_config
    from tsm_pipeline.store.reader import upgrade_columns

    old = {"simulation": {"t_final": 3.0}, "metrics": windows}
    assert RunConfig.model_validate(upgrade_config(old)) == cfg
    frame = pd.DataFrame({"metrics.torque_window[0]": [0.5, None], "evaluation.torque_window[0]": [None, 1.0],
                          "metrics.max_abs_ee": [1e-4, 2e-4]})
    up = upgrade_columns(frame)
    assert list(up.columns) == ["evaluation.torque_window[0]", "metrics.max_abs_ee"]
    assert up["evaluation.torque_window[0]"].tolist() == [0.5, 1.0]


def test_the_baseline_rejects_the_tsm_epsilon_and_names_epsilon_R():
    msg = errors_of(cases={"eq4.5": {"controller": {"kind": "zergeroglu", "epsilon": 0.1}}})
    assert "controller.zergeroglu.epsilon: Extra inputs are not permitted" in msg and "did you mean 'epsilon_R'?" in msg
    msg = errors_of(grid={"controller.epsilon": [0.1]}, cases={"eq4.5": {"controller": {"kind": "zergeroglu"}}})
    assert "has no field 'epsilon'. Did you mean 'epsilon_R'?" in msg


def test_equivalent_specs_give_the_same_id():
    a = RunConfig.model_validate({"controller": {"kind": "tsm", "epsilon": 1, "alpha_1": "3 / 5"}})
    b = RunConfig.model_validate({"controller": {"epsilon": 1.0}})
    assert run_id(a) == run_id(b) == run_id(b.model_dump(mode="json"))
    assert run_id(a) != run_id(RunConfig())


def test_floats_are_hashed_exactly():
    a = RunConfig.model_validate({"controller": {"epsilon": 0.1 + 0.2}})
    b = RunConfig.model_validate({"controller": {"epsilon": 0.3}})
    assert run_id(a) != run_id(b)
    assert '"epsilon":0.30000000000000004' in canonical_json(a)


def test_canonical_json_has_sorted_keys_defaults_and_schema_version():
    text = canonical_json(RunConfig())
    assert text.startswith('{"controller":') and '"schema_version":1' in text and " " not in text
    assert '"max_joint_speed":1000.0' in text  # defaults are filled


class _SimulationV2(Simulation):
    integrator: Literal["rk4", "euler"] = "rk4"


class _Extras(Spec):
    gain: float = 1.0


class _RunConfigV2(RunConfig):
    simulation: _SimulationV2 = _SimulationV2()
    extras: _Extras = _Extras()


def test_adding_a_defaulted_field_keeps_old_ids():
    for data in ({}, {"controller": {"kind": "zergeroglu"}}, {"simulation": {"dt": 1e-6, "control_period": 1e-6}},
                 {"uncertainty": {"noise": {"kind": "white", "std": 1e-3}}}):
        old, new = RunConfig.model_validate(data), _RunConfigV2.model_validate(data)
        assert "integrator" in new.model_dump()["simulation"]
        assert run_id(new) == run_id(old)
    changed = _RunConfigV2.model_validate({"simulation": {"integrator": "euler"}})
    assert run_id(changed) != run_id(RunConfig())
    assert run_id(_RunConfigV2.model_validate({"extras": {"gain": 2.0}})) != run_id(RunConfig())


def test_changing_a_default_changes_the_id():
    """The documented trade-off: a v1 field is always hashed with its value, so a new default is a new run."""

    class _Sim(Simulation):
        max_joint_speed: float = 500.0

    class _Cfg(RunConfig):
        simulation: _Sim = _Sim()

    assert run_id(_Cfg()) != run_id(RunConfig())


def test_version_one_field_list_still_matches_the_schema():
    """A v1 field may not disappear without a new schema_version (old ids would silently change)."""
    current = {v1_path(p) for p in schema_paths()}
    missing = _V1_FIELDS - current
    assert not missing, f"fields of schema version 1 removed or renamed: {sorted(missing)}"


def test_every_field_added_after_version_one_is_registered_with_its_default():
    """Adding a field to the schemas? Register its default in identity._ADDED_FIELDS, or in the controller's
    declaration (``added_fields``) for a controller's field (old ids stay valid).
    Changing the default of a registered field? Do not edit the registry: new runs get new ids."""
    added = [p for p in schema_paths() if not hashed_whole(p)]
    unregistered = [p for p in added if p not in added_fields()]
    assert not unregistered, ("register these fields and their defaults in identity._ADDED_FIELDS (a controller's: "
                              f"in its declaration's added_fields): {unregistered}")


def test_a_registered_field_whose_default_changes_gives_new_ids(monkeypatch):
    monkeypatch.setitem(_ADDED_FIELDS, "simulation.integrator", "rk4")

    class _SimEuler(Simulation):
        integrator: Literal["rk4", "euler"] = "euler"  # the default changed after registration

    class _Cfg(RunConfig):
        simulation: _SimEuler = _SimEuler()

    assert run_id(_RunConfigV2()) == run_id(RunConfig())  # registered default: old ids kept
    assert run_id(_Cfg()) != run_id(RunConfig())  # new default: a new run


def test_another_union_branch_changes_the_id():
    physical = {"kind": "physical", "masses": [1, 1, 1], "com": [0.2, 0.2, 0.1], "inertias": [0.1, 0.1, 0.1]}
    assert run_id(RunConfig.model_validate({"robot": {"dynamics": physical}})) != run_id(RunConfig())
