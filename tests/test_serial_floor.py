"""The A-optimal perfect tracker on the generic core (sim.serial_floor): for n = 3 the closed form's, and for
any n a motion that tracks the circle exactly with e^a = 0 under the torque it reports."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from tsm_pipeline.config.schemas import RunConfig
from tsm_pipeline.model import serial as se
from tsm_pipeline.model.extended import extended_task
from tsm_pipeline.model.trajectories import desired_motion
from tsm_pipeline.sim.arm_chain import true_chain
from tsm_pipeline.sim.compile import trajectory_params
from tsm_pipeline.sim.floor import floor_metrics, torque_floor
from tsm_pipeline.sim.serial_floor import serial_floor_metrics, serial_torque_floor

PHYSICAL = {"kind": "physical", "masses": [3.0, 2.5, 1.5], "com": [0.2, 0.18, 0.15], "inertias": [0.04, 0.027, 0.011]}
SHORT = {"simulation": {"t_final": 2.0}, "evaluation": {"torque_window": [0.5, 2.0], "error_window": [1.5, 2.0]}}


def test_for_the_papers_arm_it_is_the_closed_forms_tracker():
    cfg = {"robot": {"dynamics": PHYSICAL}, **SHORT}
    ours, ref = serial_torque_floor(cfg), torque_floor(cfg)
    for name in ("q", "qd", "qdd", "tau"):
        a, b = getattr(ours, name), getattr(ref, name)
        assert np.max(np.abs(a - b)) <= 1e-9 * max(1.0, np.max(np.abs(b))), name
    window = tuple(SHORT["evaluation"]["torque_window"])
    for key, value in floor_metrics(cfg, window).items():
        assert serial_floor_metrics(cfg, window)[key] == pytest.approx(value, rel=1e-10)


@pytest.mark.parametrize("n", [4, 5])
def test_for_a_planar_arm_the_motion_tracks_exactly_with_ea_zero_under_its_torque(n):
    links = [{"length": 0.9 / n, "mass": 4.0 / n, "com": 0.45 / n, "inertia": 0.02 / n} for _ in range(n)]
    cfg = RunConfig.model_validate({"robot": {"kind": "planar", "links": links}, **SHORT})
    fl = serial_torque_floor(cfg)
    chain, d = true_chain(cfg)
    kind, params = trajectory_params(cfg)
    obj_args = (np.array(cfg.objective.q_rest or cfg.robot.q_init, float),
                cfg.objective.c_A * np.array(cfg.objective.K_A, float))
    for i in range(0, fl.t.size, 250):
        p, pd, pdd = desired_motion(kind, tuple(float(x) for x in params), float(fl.t[i]))
        task = extended_task(chain, fl.q[i], *obj_args)
        assert np.allclose(task.f[:2], p[:2], atol=1e-11) and np.allclose(task.f[2:], 0.0, atol=1e-11)
        assert np.allclose(task.J @ fl.qd[i], np.r_[pd[:2], np.zeros(n - 2)], atol=1e-10)
        # the plant (2.1) under tau* and its friction accelerates as qdd*: the torque is the motion's
        qdd = se.accelerations(chain, fl.q[i], fl.qd[i], fl.tau[i], d, cfg.robot.q_init)
        assert np.allclose(qdd, fl.qdd[i], rtol=1e-9, atol=1e-9)
    # qd* is the time derivative of q*, qdd* of qd* (central differences on the recording grid)
    h = fl.t[1] - fl.t[0]
    assert np.max(np.abs((fl.q[2:] - fl.q[:-2]) / (2 * h) - fl.qd[1:-1])) < 1e-4
    assert np.max(np.abs((fl.qd[2:] - fl.qd[:-2]) / (2 * h) - fl.qdd[1:-1])) < 1e-3


def test_the_perfect_tracker_is_refused_outside_the_position_tasks():
    """The A-optimal tracker covers the position tasks (the paper's arm, a planar arm, a URDF arm); a pose task gets
    a clear error (the runner asks ``has_floor`` first and stores no floor for it)."""
    from tsm_pipeline.config.schemas import RunConfig
    from tsm_pipeline.sim.serial_floor import has_floor, serial_torque_floor

    planar = {"robot": {"kind": "planar", "links": [{"length": 0.3, "mass": 1.0, "com": 0.15, "inertia": 0.01}] * 4}}
    assert has_floor(RunConfig.model_validate(planar)) and has_floor(RunConfig())
    pose = RunConfig.model_validate({**planar, "task": {"kind": "pose"}})
    assert not has_floor(pose)
    with pytest.raises(ValueError, match="position tasks"):
        serial_torque_floor(pose)


def panda_path_a(**overrides) -> RunConfig:
    """The Panda on its path (a) of experiments/panda.yaml (the paper's circle in the horizontal plane through the
    hand's start position), the study's base with ``overrides``."""
    pytest.importorskip("pinocchio")
    from tsm_pipeline.config import urdf as urdf_info

    try:
        urdf_info.packaged_files("panda")
    except urdf_info.MissingExtra:
        pytest.skip("the Panda needs example-robot-data (the extra [robots])")
    study = yaml.safe_load((Path(__file__).parents[1] / "experiments" / "panda.yaml").read_text())
    return RunConfig.model_validate({**study["base"], "trajectory": study["zip"][0]["trajectory"][0], **overrides})


def test_for_the_panda_the_motion_tracks_path_a_with_ea_zero_under_its_torque():
    """The spatial position task (m = 3, r = 4, the reduced-gradient basis of the run's basic joints): q* is on the
    path (by ChainArm's own forward kinematics) with e^a = 0, J qd* = (p_d', 0), and the plant (2.1) under tau*
    accelerates as qdd*."""
    from tsm_pipeline.model.trajectories import desired_pose
    from tsm_pipeline.sim.arm import ChainArm
    from tsm_pipeline.sim.compile import run_objective, task_trajectory
    from tsm_pipeline.sim.serial_floor import has_floor

    cfg = panda_path_a(simulation={"t_final": 2.0, "dt": 5.0e-5, "control_period": 1.0e-3},
                       evaluation={"torque_window": [0.5, 2.0], "error_window": [1.0, 2.0]})
    assert has_floor(cfg)
    fl = serial_torque_floor(cfg)
    chain, d = true_chain(cfg)
    arm, obj = ChainArm.from_config(cfg), run_objective(cfg, chain)
    kind, params = task_trajectory(cfg, chain)
    p_d = np.array([desired_pose(kind, params, float(ti))["p"] for ti in fl.t])
    assert np.linalg.norm(arm.forward(fl.q) - p_d, axis=1).max() < 1e-9
    for i in range(0, fl.t.size, 100):
        task = extended_task(chain, fl.q[i], obj.q_rest, obj.cK, obj.normalized, space=obj.space, basic=obj.basic)
        assert np.abs(task.f[3:]).max() < 1e-9
        v = desired_pose(kind, params, float(fl.t[i]))["v"]
        assert np.allclose(task.J @ fl.qd[i], np.r_[v, np.zeros(4)], atol=1e-10)
        qdd = se.accelerations(chain, fl.q[i], fl.qd[i], fl.tau[i], d, cfg.robot.q_init)
        assert np.allclose(qdd, fl.qdd[i], rtol=1e-9, atol=1e-9)
        assert np.allclose(arm.torque(fl.q[i:i + 1], fl.qd[i:i + 1], fl.qdd[i:i + 1])[0], fl.tau[i], atol=1e-9)
    h = fl.t[1] - fl.t[0]
    assert np.max(np.abs((fl.q[2:] - fl.q[:-2]) / (2 * h) - fl.qd[1:-1])) < 1e-4
    assert np.max(np.abs((fl.qd[2:] - fl.qd[:-2]) / (2 * h) - fl.qdd[1:-1])) < 1e-3


@pytest.mark.slow
def test_a_stored_panda_run_gets_its_floor_columns():
    """``pipeline.runner.execute_run`` fills metrics.floor_* for the Panda (a short jt_pd run on path (a)): the
    spatial position task has its A-optimal tracker now, and the run's torque is of its size."""
    from tsm_pipeline.config.identity import run_id
    from tsm_pipeline.pipeline.runner import execute_run

    cfg = panda_path_a(simulation={"t_final": 1.0, "dt": 5.0e-5, "control_period": 1.0e-3},
                       evaluation={"torque_window": [0.2, 1.0], "error_window": [0.5, 1.0]},
                       controller={"kind": "jt_pd", "K_p": 1.0e5, "K_v": 300.0})
    rec = execute_run(run_id(cfg), cfg.model_dump(mode="json"))
    assert rec["status"] == "ok" and "floor_error" not in rec, rec.get("floor_error")
    window = tuple(cfg.evaluation.torque_window)
    ref = serial_floor_metrics(cfg, window)
    for key, value in ref.items():
        assert rec["metrics"][key] == pytest.approx(value, rel=1e-12)
    assert 0.5 < rec["metrics"]["torque_norm_l2"] / ref["floor_torque_norm_l2"] < 2.0
