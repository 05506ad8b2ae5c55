"""Paths into a list of sections: a study varies or samples one link of a planar arm, robot.links[i].field,
the name the run index gives the column; bad paths are refused naming n and the rule."""

from __future__ import annotations

import pytest

from tsm_pipeline.config.fields import path_parts, schema_parts, unit_of
from tsm_pipeline.pipeline.study import Study, StudyError, check_path
from tsm_pipeline.store import flatten

LINK = {"length": 0.3, "mass": 1.0, "com": 0.15, "inertia": 0.01}
FRICTION = {"d0": 2.0, "d1": 2.0, "d2": 5.0, "d3": 2.0, "d4": 0.2}


def _study(**blocks) -> Study:
    links = [dict(LINK, friction=FRICTION), dict(LINK, length=0.36, mass=2.0), dict(LINK), dict(LINK)]
    return Study.model_validate({
        "schema_version": 1, "name": "links",
        "base": {"robot": {"kind": "planar", "links": links}, "simulation": {"t_final": 0.1},
                 "evaluation": {"torque_window": [0.0, 0.1], "error_window": [0.05, 0.1]},
                 "controller": {"kind": "tsm", "switching": "boundary_layer"}},
        **blocks})


def test_the_parts_of_a_path_name_its_list_entries():
    assert path_parts("robot.links[1].mass") == [("robot", None), ("links", 1), ("mass", None)]
    assert schema_parts("robot.links[0].friction.d2") == ["robot", "links", "friction", "d2"]
    assert unit_of("robot.links[1].mass") == unit_of("robot.links[0].mass") == "kg"
    assert unit_of("robot.links[0].friction.d2") == unit_of("uncertainty.friction.d2")


def test_a_grid_over_one_links_field_changes_that_link_only_and_names_the_index_column():
    runs = _study(grid={"robot.links[2].length": [0.25, 0.35]}).expand()
    assert [r.config.robot.links[2].length for r in runs] == [0.25, 0.35]
    assert all(r.config.robot.links[1].length == 0.36 and r.config.robot.links[3].length == 0.3 for r in runs)
    assert runs[0].run_id != runs[1].run_id
    flat = flatten(runs[1].config.model_dump(mode="json"))
    assert flat["robot.links[2].length"] == 0.35  # the sampled path is the index's column


def test_a_sample_draws_a_links_mass_and_its_friction_inside_their_ranges_and_reproducibly():
    spec = {"sample": {"n": 6, "fields": {"robot.links[1].mass": {"uniform": [1.5, 2.5]},
                                          "robot.links[0].friction.d2": {"relative": 0.2}}}}
    runs = _study(**spec).expand()
    masses = [r.config.robot.links[1].mass for r in runs]
    d2 = [r.config.robot.links[0].friction.d2 for r in runs]
    assert all(1.5 <= m <= 2.5 for m in masses) and len(set(masses)) == 6
    assert all(4.0 <= d <= 6.0 for d in d2) and len(set(d2)) == 6
    assert all(r.config.robot.links[0].mass == 1.0 and r.config.robot.links[2].mass == 1.0 for r in runs)
    again = _study(**spec).expand()
    assert [r.run_id for r in again] == [r.run_id for r in runs]


@pytest.mark.parametrize(("path", "message"), [
    ("robot.links.mass", "robot.links is a list of sections, so name one entry, e.g. robot.links[0].mass"),
    ("robot[0].X", "robot is a section, not a list of them; drop [0]"),
    ("robot.links[0].masss", "Did you mean 'mass'?"),
    ("uncertainty.X_hat[0][1]", "a path names one element of a vector"),
])
def test_a_bad_path_into_the_links_is_refused_naming_the_rule(path, message):
    with pytest.raises(StudyError, match=message.replace("[", r"\[").replace("]", r"\]").replace(".", r"\.")):
        check_path(path)


def test_a_link_the_arm_does_not_have_is_refused_naming_n():
    with pytest.raises(StudyError, match=r"links has 4 entries, \[0\] to \[3\]"):
        _study(sample={"n": 1, "fields": {"robot.links[4].mass": {"uniform": [1.0, 2.0]}}}).expand()


def test_a_draw_outside_the_schemas_range_is_refused_before_any_run():
    with pytest.raises(StudyError, match="admissible range > 0"):
        _study(sample={"n": 1, "fields": {"robot.links[0].mass": {"uniform": [-1.0, 2.0]}}}).expand()
