"""The robot section is a union on kind (issue 21 item 2): the paper's arm (default) or a planar arm of any n."""

from __future__ import annotations

import math

import pytest
import yaml
from pydantic import ValidationError

from tsm_pipeline import run_id
from tsm_pipeline.config.schemas import PaperArm, PlanarArm, RunConfig
from tsm_pipeline.pipeline.study import format_validation_error

ISSUE_FORM = """
robot:
  kind: planar
  links:   # length [m], mass [kg], com: distance from the joint along the link [m],
           # inertia: about the centre of mass, normal to the plane [kg m^2]
    - {length: 0.4, mass: 2.0, com: 0.2, inertia: 0.03}
    - {length: 0.36, mass: 2.0, com: 0.18, inertia: 0.02}
    - {length: 0.3, mass: 1.0, com: 0.15, inertia: 0.01}
  q0: [-1.5707963, 1.5707963, 0.0]   # default: (-pi/2, pi/2, 0, ..., 0)
"""


def planar(n: int, **robot) -> dict:
    links = [{"length": 0.3, "mass": 1.0, "com": 0.15, "inertia": 0.01} for _ in range(n)]
    return {"robot": {"kind": "planar", "links": links, **robot}}


def errors(data: dict) -> str:
    with pytest.raises(ValidationError) as info:
        RunConfig.model_validate(data)
    return " ".join(format_validation_error(info.value))


def test_the_issues_planar_form_validates():
    cfg = RunConfig.model_validate(yaml.safe_load(ISSUE_FORM))
    assert isinstance(cfg.robot, PlanarArm) and cfg.robot.n == 3
    assert cfg.robot.X == (0.4, 0.36, 0.3) and cfg.robot.links[2].inertia == 0.01


def test_the_paper_arm_stays_the_default_with_its_ids():
    assert isinstance(RunConfig().robot, PaperArm) and RunConfig().robot.n == 3
    assert run_id({}) == run_id({"robot": {"kind": "paper"}}) == "686b71bd63e5ae94"  # the id before the union
    assert run_id({"robot": {"X": [0.4, 0.36, 0.31]}}) == run_id({"robot": {"kind": "paper", "X": [0.4, 0.36, 0.31]}})


@pytest.mark.parametrize("n", [2, 4, 7])
def test_any_n_validates_with_no_uncertainty_given_and_its_defaults_follow_a_rule_of_n(n):
    cfg = RunConfig.model_validate(planar(n))
    X = cfg.robot.X
    assert cfg.robot.q_init == (-math.pi / 2, math.pi / 2) + (0.0,) * (n - 2) and cfg.robot.qd_init == (0.0,) * n
    assert cfg.uncertainty.X_hat == X  # exact kinematics unless given
    assert cfg.uncertainty.X_lower == pytest.approx([0.7 * x for x in X])
    assert cfg.uncertainty.X_upper == pytest.approx([1.4 * x for x in X])
    assert cfg.objective.K_A == (0.05,) * n


def test_given_estimates_win_over_the_rule_and_still_meet_2_6():
    cfg = RunConfig.model_validate({**planar(4), "uncertainty": {"X_hat": [0.33, 0.3, 0.27, 0.3]}})
    assert cfg.uncertainty.X_hat == (0.33, 0.3, 0.27, 0.3) and cfg.uncertainty.X_upper[0] == pytest.approx(0.42)
    assert "uncertainty.X_hat[0] = 0.5 lies outside [X_lower, X_upper]" in errors(
        {**planar(4), "uncertainty": {"X_hat": [0.5, 0.3, 0.3, 0.3]}})


@pytest.mark.parametrize("data, message", [
    (planar(4, q0=[0.0, 0.0, 0.0]), "robot.q0 has 3 entries; this arm has n = 4 joints (robot.links), so it needs 4"),
    (planar(5, qd0=[0.0] * 4), "robot.qd0 has 4 entries; this arm has n = 5 joints"),
    ({**planar(4), "objective": {"K_A": [0.05] * 3}}, "objective.K_A has 3 entries; this arm (robot.links) has n = 4"),
    ({**planar(4), "hardware": {"torque_limit": [10.0] * 3}}, "hardware.torque_limit has 3 entries; this arm"),
    ({**planar(4), "uncertainty": {"X_hat": [0.3] * 5}}, "uncertainty.X_hat has 5 entries; this arm (robot.links) "
                                                          "has n = 4 joints, so it needs 4"),
    ({"hardware": {"torque_limit": [10.0] * 4}}, "hardware.torque_limit has 4 entries; the paper's arm has n = 3"),
    (planar(1), "robot.links has 1 link(s); a planar arm needs n >= 2"),
    ({**planar(3), "uncertainty": {"Y_hat": [1.0] * 11}}, "uncertainty.Y_hat is the paper arm's estimate"),
    ({"robot": {"kind": "planar", "links": [{"length": 0.3, "mass": 1.0, "com": 0.1}] * 3}},
     "robot.planar.links[0].inertia: Field required"),
    ({"robot": {"kind": "scara"}}, "robot: unknown kind 'scara'; the valid kinds are 'paper', 'planar'"),
])
def test_every_length_follows_n_and_a_bad_arm_is_named(data, message):
    assert message in errors(data)


def test_the_paper_arms_errors_keep_their_paths():
    assert "robot.q0 has 2 entries" in errors({"robot": {"q0": [0.0, 0.0]}})
    assert "robot.X[1]: Input should be greater than 0" in errors({"robot": {"X": [0.4, -0.1, 0.3]}})


@pytest.mark.parametrize("i", [0, 2])
def test_a_planar_arm_is_its_own_run_and_every_link_parameter_is_in_its_id(i):
    ids = {run_id(planar(3)), run_id(planar(4)), run_id(planar(3, q0=[-1.5, 1.5, 0.0])),
           run_id({**planar(3), "robot": {**planar(3)["robot"], "gravity": 9.8}})}
    for key, value in (("length", 0.31), ("mass", 1.5), ("com", 0.1), ("inertia", 0.02),
                       ("friction", {"d2": 4.0})):
        other = planar(3)
        other["robot"]["links"][i] = {**other["robot"]["links"][i], key: value}
        ids.add(run_id(other))
    assert len(ids) == 9 and run_id({}) not in ids
