"""The task section (config.schemas.Task): the position task by default with every id unchanged, the pose task, the
trajectories that carry an orientation, and validators that name the field and the rule."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from tsm_pipeline import run_id
from tsm_pipeline.config.schemas import Circle3D, Figure8, PoseTask, PositionTask, RunConfig
from tsm_pipeline.pipeline.study import format_validation_error


def planar(n: int, **more) -> dict:
    links = [{"length": 0.3, "mass": 1.0, "com": 0.15, "inertia": 0.01} for _ in range(n)]
    return {"robot": {"kind": "planar", "links": links}, **more}


def errors(data: dict) -> str:
    with pytest.raises(ValidationError) as info:
        RunConfig.model_validate(data)
    return " ".join(format_validation_error(info.value))


def test_the_position_task_is_the_default_and_keeps_every_id():
    assert isinstance(RunConfig().task, PositionTask) and RunConfig().task_dimensions == (2, 2)
    assert run_id({}) == run_id({"task": {"kind": "position"}}) == run_id({"task": {}}) == "686b71bd63e5ae94"
    for spec in (planar(4), {"trajectory": {"kind": "lemniscate"}}, {"controller": {"kind": "osc"}}):
        assert run_id(spec) == run_id({**spec, "task": {"kind": "position"}})
    # a planar trajectory's orientation fields at their defaults are not part of the id either
    assert run_id({}) == run_id({"trajectory": {"kind": "circle", "phi": None, "turning": False}})


def test_a_pose_task_is_its_own_run_and_its_orientation_is_in_its_id():
    pose = planar(4, task={"kind": "pose"})
    cfg = RunConfig.model_validate(pose)
    assert isinstance(cfg.task, PoseTask) and cfg.task_dimensions == (3, 2)
    ids = {run_id(planar(4)), run_id(pose), run_id({**pose, "trajectory": {"phi": 0.3}}),
           run_id({**pose, "trajectory": {"phi": 0.3, "turning": True}}),
           run_id({**pose, "trajectory": {"kind": "setpoint", "point": [0.5, 0.3], "phi": 0.3}})}
    assert len(ids) == 5


@pytest.mark.parametrize("data, message", [
    ({"task": {"kind": "pose"}}, "task: {kind: pose} is the (x, y, phi), m = 3: the law needs a redundant arm, n >= m "
     "+ 1 = 4 joints, and the paper's arm has n = 3"),
    (planar(3, task={"kind": "pose"}), "and this arm has n = 3: add joints or use task: {kind: position}"),
    (planar(4, trajectory={"phi": 0.2}), "trajectory.phi (or turning) is a pose task's desired orientation, and task: "
     "{kind: position} (the default) has none"),
    (planar(4, trajectory={"turning": True}), "trajectory.phi (or turning) is a pose task's desired orientation"),
    (planar(4, trajectory={"kind": "circle3d"}), "trajectory.kind = 'circle3d' is a 3-D motion and this arm is "
     "planar: use circle, setpoint or lemniscate"),
    ({"trajectory": {"kind": "figure8"}}, "trajectory.kind = 'figure8' is a 3-D motion and the paper's arm is planar"),
    ({"task": {"kind": "twist"}}, "task: unknown kind 'twist'"),
])
def test_a_task_that_does_not_fit_the_arm_or_the_trajectory_is_named(data, message):
    assert message in errors(data)


def test_a_3d_trajectorys_plane_needs_a_unit_normal():
    with pytest.raises(ValidationError, match=r"trajectory.normal = \[0.0, 1.0, 1.0\] has length 1.41421: the "
                                              r"plane's normal must be a unit vector"):
        Circle3D(normal=(0.0, 1.0, 1.0))
    assert Figure8().normal == (1.0, 0.0, 0.0) and Figure8().omega == pytest.approx(3.141592653589793)
