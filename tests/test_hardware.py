"""Hardware effects of the servo loop: quantised sensors, torque saturation, computation delay."""

import numpy as np
import pytest

from tsm_pipeline import simulate
from tsm_pipeline.config.identity import run_id
from tsm_pipeline.config.schemas import as_config
from tsm_pipeline.model.trajectories import desired_motion
from tsm_pipeline.sim.compile import compile_config
from tsm_pipeline.sim.loop import _quantum

SERVO = {"simulation": {"t_final": 0.05, "dt": 1e-4, "control_period": 1e-3, "record_period": 1e-3},
         "controller": {"kind": "tsm", "switching": "implicit"},
         "evaluation": {"torque_window": [0, 0.05], "error_window": [0, 0.05]}}


def _run(hardware):
    return simulate({**SERVO, "hardware": hardware})


def test_default_hardware_is_off_and_keeps_the_run_id():
    r = _run({})
    np.testing.assert_array_equal(r.v, r.v_cmd)
    assert run_id(as_config(SERVO)) == run_id(as_config({**SERVO, "hardware": {"delay": 0}}))
    assert run_id(as_config(SERVO)) != run_id(as_config({**SERVO, "hardware": {"delay": 1}}))


def test_quantum_is_the_nearest_multiple():
    assert _quantum(0.26, 0.1) == pytest.approx(0.3)
    assert _quantum(-0.24, 0.1) == pytest.approx(-0.2)
    assert _quantum(0.123, 0.0) == 0.123


def test_delay_applies_the_command_of_t_k_from_t_k_plus_d():
    for d in (1, 3):
        r = _run({"delay": d})
        np.testing.assert_array_equal(r.v[:d], 0.0)
        np.testing.assert_array_equal(r.v[d:], r.v_cmd[:-d])


def test_torque_limit_saturates_the_applied_torque_and_the_metrics_use_it():
    free = _run({})
    limit = 0.5 * np.abs(free.v_cmd).max(axis=0)
    r = _run({"torque_limit": limit.tolist()})
    assert np.all(np.abs(r.v) <= limit + 1e-12)
    assert np.any(np.abs(r.v_cmd) > limit)  # the command exceeded it: saturation happened
    np.testing.assert_array_equal(r.v, np.clip(r.v_cmd, -limit, limit))
    assert r.metrics()["peak_torque"] <= np.linalg.norm(limit) + 1e-12


def test_task_sensor_reads_the_position_on_its_grid():
    res = 1e-4
    r = _run({"task_sensor_resolution": res})
    cfg = as_config({**SERVO, "hardware": {"task_sensor_resolution": res}})
    m = compile_config(cfg).model
    p = np.array([desired_motion(m.traj_kind, m.traj_params, t)[0] for t in r.t])
    read = (r.e_hat[:, :2] + p) / res  # e_hat is the e the controller used: read position - p_d
    np.testing.assert_allclose(read, np.round(read), atol=1e-6)
    assert np.abs(r.e_hat[:, :2] - r.e[:, :2]).max() <= res / 2 + 1e-12


def test_encoder_quantisation_changes_what_the_controller_sees():
    r0, r1 = _run({}), _run({"encoder_resolution": 2 * np.pi / 2**10})
    assert not np.array_equal(r0.v_cmd, r1.v_cmd)
    np.testing.assert_array_equal(r1.v, r1.v_cmd)
