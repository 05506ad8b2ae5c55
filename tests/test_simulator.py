"""The closed loop: each controller tracks, results are reproducible, failures are statuses."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from tsm_pipeline import RunConfig, paper, simulate
from tsm_pipeline.sim.noise import noise_paths

CONTROLLERS = {c.case: c.config for c in paper.CONTROLLERS}


def short(t_final: float) -> dict:
    """A run of ``t_final`` seconds with its metric windows over the whole run."""
    return {"simulation": {"t_final": t_final},
            "evaluation": {"torque_window": [0, t_final], "error_window": [0, t_final]}}


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_short_closed_loop_run_reduces_the_task_error(name):
    r = simulate({"controller": CONTROLLERS[name], **short(1.5)})
    assert r.status == "ok"
    e0, e1 = np.linalg.norm(r.e_e[0]), np.linalg.norm(r.e_e[-1])
    assert e1 < 0.25 * e0, f"{name}: ||e^e|| {e0:.3f} -> {e1:.3f}"
    assert r.t.shape == (1501,) and r.q.shape == (1501, 3) and r.v.shape == (1501, 3)


def test_paper_scenario_tracks_to_below_1e_minus_3():
    """Section 4: (3.13),(3.23) tracks the circle with |e^e| < 1e-3 over [5, 9] and e^a ~ 0."""
    r = simulate({"controller": paper.C323.config})
    m = r.metrics()
    assert m["max_abs_ee"] < paper.TRACKING_TOLERANCE and m["max_abs_ea"] < paper.TRACKING_TOLERANCE
    assert m["settling_time"] < paper.ERROR_WINDOW[0]
    assert m["torque_norm_integral"] > m["torque_norm_l2"] > 0


def test_same_inputs_and_seed_give_bit_identical_results():
    cfg = {"controller": CONTROLLERS["eq3.29-3.30"], "uncertainty": {"noise": {"kind": "wiener"}},
           "simulation": {"t_final": 0.3, "seed": 7}, "evaluation": short(0.3)["evaluation"]}
    a, b = simulate(cfg), simulate(cfg)
    for key in ("q", "qd", "v", "e", "e_hat", "s", "cum"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key))
    c = simulate({**cfg, "simulation": {"t_final": 0.3, "seed": 8}})
    assert not np.array_equal(a.e_hat, c.e_hat)


def test_noise_reaches_the_estimates_not_the_true_error():
    r = simulate({"controller": CONTROLLERS["eq3.29-3.30"], "uncertainty": {"noise": {"kind": "white", "std": 1e-3}},
                  **short(0.2)})
    assert r.status == "ok"
    assert np.abs(r.e_hat[1:, :2] - r.e_e[1:]).max() > 1e-4  # z0 carries the noise; e is the truth


def test_divergence_is_a_status_not_an_exception():
    """The baseline with both printed signs (docs/interpretation.md) is unstable: recorded as diverged with a time."""
    r = simulate({"controller": {"kind": "zergeroglu", "r_sign": "as_printed", "null_space_sign": "as_printed"},
                  **short(2.0)})
    assert r.status == "diverged" and r.reason
    assert 0 < r.t_stop < 2.0
    assert np.isfinite(r.q).all() and r.t[-1] <= r.t_stop


def test_a_run_that_diverges_at_t0_still_records_its_first_sample():
    """The stretched arm q(0) = 0 is singular: N of (2.8) is 0/0 and the torque is not finite at t = 0."""
    r = simulate({"robot": {"q0": [0.0, 0.0, 0.0]}, **short(0.01)})
    assert r.status == "diverged" and r.t_stop == 0.0
    assert r.t.tolist() == [0.0] and r.q.tolist() == [[0.0, 0.0, 0.0]]
    assert not np.isfinite(r.v[0]).all() and not np.isfinite(r.v_peak[0])


def test_e_hat_is_the_task_error_the_controller_used():
    """With estimated positions z0 of (3.27) starts at the measured e(0) + eta_e(0), which e_hat records at t = 0."""
    cfg = {"controller": CONTROLLERS["eq3.29-3.30"], "uncertainty": {"noise": {"kind": "white", "std": 1e-3}},
           "simulation": {"t_final": 0.01, "seed": 3}, "evaluation": short(0.01)["evaluation"]}
    r = simulate(cfg)
    _, eta_e = noise_paths("white", 1e-3, 1000, 1e-5, (3, 3), 3)
    np.testing.assert_array_equal(r.e_hat[0], r.e[0] + eta_e[0])


def test_coarser_control_period_uses_rk4_substeps():
    fine = simulate({"controller": CONTROLLERS["eq4.5"], **short(0.5)})
    sub = simulate({"controller": CONTROLLERS["eq4.5"], "evaluation": short(0.5)["evaluation"],
                    "simulation": {"t_final": 0.5, "dt": 1e-5, "control_period": 1e-4}})
    assert sub.steps == 5000 and sub.status == "ok"
    assert np.abs(sub.q[-1] - fine.q[-1]).max() < 1e-2


def test_uncompiled_loop_gives_the_same_result():
    """NUMBA_DISABLE_JIT=1 runs the same code as plain Python (for debugging and coverage)."""
    cfg = {"controller": CONTROLLERS["eq3.29-3.30"], "simulation": {"t_final": 0.01, "record_period": 1e-3},
           "evaluation": short(0.01)["evaluation"]}
    code = ("import json, sys; from tsm_pipeline import simulate; r = simulate(json.loads(sys.argv[1])); "
            "print(json.dumps(r.q.tolist()))")
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    out = subprocess.run([sys.executable, "-c", code, json.dumps(cfg)], env=env, capture_output=True, text=True,
                         check=True)
    q_py = np.array(json.loads(out.stdout))
    np.testing.assert_allclose(q_py, simulate(cfg).q, rtol=0, atol=1e-12)


def test_default_config_is_the_paper_setting():
    cfg = RunConfig()
    assert cfg.robot.X == (0.4, 0.36, 0.3) and cfg.uncertainty.X_hat == (0.5, 0.28, 0.35)
    assert cfg.controller.kind == "tsm" and cfg.controller.alpha_1 == "3/5"
    assert cfg.controller.alpha2 == pytest.approx(0.75)
    assert (cfg.controller.c, cfg.controller.c_prime, cfg.controller.lambda_0, cfg.controller.lambda_1) == \
        (1.46, 0.5, 51.0, 46.0)
    b = cfg.uncertainty.bounds
    assert (b.a, b.Lambda_max, b.c1, b.c2, b.c3, b.c4, b.c5, b.c6) == (0.2, 6, 10, 240, 0.07, 0.0007, 0.00022, 0.000022)
    assert cfg.simulation.dt == cfg.simulation.control_period == 1e-5
