"""Theorem 1's hypotheses along a motion, and the perfect-tracking torque floor."""

import numpy as np
import pytest

from tsm_pipeline import simulate
from tsm_pipeline.config.schemas import as_config
from tsm_pipeline.model import dynamics as dyn
from tsm_pipeline.model import kinematics as kin
from tsm_pipeline.model.trajectories import desired
from tsm_pipeline.sim.compile import model_params, true_regressor
from tsm_pipeline.sim.floor import torque_floor
from tsm_pipeline.sim.hypotheses import hypothesis_table


def short(t_final: float) -> dict:
    """A run of ``t_final`` seconds with its metric windows over the whole run."""
    return {"simulation": {"t_final": t_final},
            "evaluation": {"torque_window": [0, t_final], "error_window": [0, t_final]}}


@pytest.fixture(scope="module")
def run():
    return simulate({"controller": {"kind": "tsm", "switching": "boundary_layer"}, **short(1.0)})


def test_diagnostics_match_direct_linear_algebra(run):
    d = run.diagnostics()
    m = model_params(run.config)
    for i in (0, 400, 1000):
        q = run.q[i]
        M = dyn.mass_matrix(q, true_regressor(run.config))
        J_hat = kin.extended_jacobian(q, m.X_hat, m.objective.q_rest, m.objective.cK)
        J = kin.extended_jacobian(q, m.X, m.objective.q_rest, m.objective.cK)
        A = J_hat @ np.linalg.solve(M, J_hat.T)
        assert d["lambda_min"][i] == pytest.approx(np.linalg.eigvalsh(A)[0], rel=1e-9)
        assert d["norm_Minv"][i] == pytest.approx(np.linalg.norm(np.linalg.inv(M)), rel=1e-12)
        assert d["norm_J_err"][i] == pytest.approx(np.linalg.norm(J_hat - J), rel=1e-12)
        assert d["det_J"][i] == pytest.approx(np.linalg.det(J), rel=1e-9)


def test_exact_kinematics_satisfy_condition_3_4_trivially():
    r = simulate({"controller": {"kind": "tsm", "switching": "boundary_layer"},
                  "uncertainty": {"X_hat": [0.4, 0.36, 0.3]}, **short(0.2)})
    assert np.abs(r.diagnostics()["norm_J_err"]).max() == 0.0


def test_alpha0_bounds_the_disturbance_once_the_sign_vector_norm_is_counted():
    """(2.4) with scalar d2, d3 misses ||sign(qd)|| <= sqrt(3); with sqrt(3)-scaled bounds it holds."""
    k = np.sqrt(3.0)
    cfg = {"controller": {"kind": "tsm", "switching": "boundary_layer"}, **short(1.0),
           "uncertainty": {"bounds": {"friction": {"d2_upper": 5.0 * k, "d3_upper": 2.0 * k}}}}
    r = simulate(cfg)
    rows = {row["hypothesis"][:5]: row for row in hypothesis_table(r.t, r.diagnostics())}
    assert rows["(2.2)"]["holds"]


def test_floor_motion_tracks_exactly_and_is_optimal():
    fl = torque_floor(short(1.0))
    cfg = as_config({})
    m = model_params(cfg)
    for i in (0, 500, 1000):
        p, pd, _ = desired(m.traj_kind, m.traj_params, fl.t[i])
        f = kin.extended_task(fl.q[i], m.X, m.objective.q_rest, m.objective.cK)
        np.testing.assert_allclose(f, [*p, 0.0], atol=1e-11)
    # qd* and qdd* are the time derivatives of q*(t) (central differences on the 1 ms grid)
    h = fl.t[1] - fl.t[0]
    np.testing.assert_allclose(fl.qd[1:-1], (fl.q[2:] - fl.q[:-2]) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(fl.qdd[1:-1], (fl.qd[2:] - fl.qd[:-2]) / (2 * h), atol=1e-5)


def test_floor_torque_drives_the_plant_along_the_desired_path():
    """Open loop: integrating the plant under tau*(t) from (q*(0), qd*(0)) reproduces q*(t)."""
    cfg = as_config({"simulation": {"t_final": 0.3, "record_period": 1e-5}, "evaluation": short(0.3)["evaluation"]})
    fl = torque_floor(cfg)
    m = model_params(cfg)
    Y = true_regressor(cfg)
    q, qd = fl.q[0].copy(), fl.qd[0].copy()
    worst = 0.0
    for i in range(fl.t.size - 1):
        tau = 0.5 * (fl.tau[i] + fl.tau[i + 1])  # midpoint hold: O(h^2) per step
        dyn.rk4_step_into(q, qd, tau, Y, m.d, m.q_init, fl.t[i + 1] - fl.t[i])
        worst = max(worst, np.abs(q - fl.q[i + 1]).max())
    assert worst < 1e-6, worst
