"""The A-optimal perfect tracker on the generic core (sim.serial_floor): for n = 3 the closed form's, and for
any n a motion that tracks the circle exactly with e^a = 0 under the torque it reports."""

import numpy as np
import pytest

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


def test_the_perfect_tracker_is_refused_outside_the_planar_position_task():
    """The A-optimal tracker covers the planar position task (the paper's arm, a planar arm); a pose task gets a
    clear error (the runner asks ``has_floor`` first and stores no floor for it)."""
    from tsm_pipeline.config.schemas import RunConfig
    from tsm_pipeline.sim.serial_floor import has_floor, serial_torque_floor

    planar = {"robot": {"kind": "planar", "links": [{"length": 0.3, "mass": 1.0, "com": 0.15, "inertia": 0.01}] * 4}}
    assert has_floor(RunConfig.model_validate(planar)) and has_floor(RunConfig())
    pose = RunConfig.model_validate({**planar, "task": {"kind": "pose"}})
    assert not has_floor(pose)
    with pytest.raises(ValueError, match="planar position task"):
        serial_torque_floor(pose)
