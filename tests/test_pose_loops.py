"""Closed loops of the pose and spatial tasks on the generic core (sim.serial_loop), and the baselines' laws over m.

- A planar 4R arm tracks the paper's circle with a constant desired angle phi (task: {kind: pose}, m = 3, r = 1, the
  paper's degree of redundancy) under the TSM law with the implicit switching, through ``simulate``.
- A spatial 7R arm (a shoulder of three joints meeting in a point, an elbow, a wrist: ``arm7``) tracks the paper's
  circle lifted into a horizontal plane from 0.15 m off it, as a position task (m = 3, r = 4, the reduced-gradient
  basis with the basic joints chosen at q(0)) and as a pose task (m = 6, r = 1) from 0.3 rad off the desired
  orientation, under the same law.
- One control step of osc and of jt_pd on the spatial pose (m = 6, the orientation error's E) and on the planar pose
  (m = 3) equals the law written out in numpy (pseudo-inverses, projector, the RNEA's inverse dynamics of
  ``model.serial``) on the sensor's e, e-dot and desired acceleration, to 1e-10.
- The computed bounds' reference motion tracks the planar pose exactly (e = 0), and a run's audit reads its rows.
- (slow) osc and jt_pd track the spatial pose: osc up to the wrist's friction, which it does not model; jt_pd
  within the sampled-data limit of its damping on the light last link (the default gains need h = 5e-6 s).

The explicit switchings chatter on the planar pose at dt = 1e-5 s with the paper's gains: the angle's row of J
(all ones) makes lambda_max(J M^-1 J^T) ~ 140 against ~ 4 for the position task, so the implicit switching is the
one these runs take (docs/servo.md).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from arms import arm7

import tsm_pipeline as tp
from tsm_pipeline.config.schemas import RunConfig
from tsm_pipeline.control import jt_pd as jt_pd_law
from tsm_pipeline.control import osc as osc_law
from tsm_pipeline.controllers.registry import declaration
from tsm_pipeline.controllers.tsm import record as tsm_record
from tsm_pipeline.model import serial as se
from tsm_pipeline.model.extended import SPATIAL_POSE, SPATIAL_POSITION, basic_joints, task_objective
from tsm_pipeline.model.trajectories import CIRCLE_3D, N_PARAMS, desired_pose, desired_task, plane_basis
from tsm_pipeline.sim.arm_chain import true_chain
from tsm_pipeline.sim.bounds_estimate import TaskAt, reference_postures
from tsm_pipeline.sim.compile import bounds_params, computed_bounds, run_objective, task_trajectory
from tsm_pipeline.sim.serial_loop import control_step_into
from tsm_pipeline.sim.serial_run import (
    nominal_input_gain,
    serial_run,
    serial_run_from_config,
    serial_work,
    simulate_serial,
)

LINKS4 = [{"length": 0.4, "mass": 3.0, "com": 0.2, "inertia": 0.04},
          {"length": 0.36, "mass": 2.5, "com": 0.18, "inertia": 0.027},
          {"length": 0.3, "mass": 1.5, "com": 0.15, "inertia": 0.011},
          {"length": 0.2, "mass": 0.5, "com": 0.1, "inertia": 0.005}]
Q0 = np.array([0.3, 0.6, 0.5, -1.2, 0.4, 0.9, 0.2])


def rotation(k, theta):
    k = np.asarray(k, float) / np.linalg.norm(k)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(theta) * K + (1.0 - np.cos(theta)) * K @ K


def circle_around(chain, q0, turning=0.0):
    """The paper's circle (0.15 m, 1 rad/s) in a horizontal plane centred at the tip's start (0.15 m off the circle),
    the desired orientation the start's turned by 0.3 rad about x."""
    _, _, R0, p0 = se.frames(chain, q0)
    u, v = plane_basis((0.0, 0.0, 1.0))
    params = np.zeros(N_PARAMS)
    params[0:3], params[3:6], params[6:9], params[9:12] = p0, u, v, (0.15, 1.0, 0.0)
    params[12:21], params[21] = (rotation((1.0, 0.0, 0.0), 0.3) @ R0).reshape(9), turning
    return CIRCLE_3D, params


FRICTION = (0.5, 0.5, 0.5, 0.2, 0.2)  # d0..d4 of (2.3)


def spatial_run(kind: str, space: int, t_final: float, chain_hat=None, friction=FRICTION, dt=1e-5, **ctl):
    chain = arm7()
    cfg = RunConfig.model_validate({"controller": {"kind": kind, **ctl}})
    if kind == "tsm":  # the implicit switching's b of this arm (serial_run_from_config does it for a planar arm)
        obj = task_objective(Q0, 0.05, True, space, basic_joints(chain, Q0, space))
        b = nominal_input_gain(chain, chain, obj, Q0, True)
        cfg = cfg.model_copy(update={"controller": cfg.controller.model_copy(update={"b_nominal": b})})
        record = tsm_record(cfg, None)
    else:
        record = declaration(kind).record(cfg, SimpleNamespace(Y=()))
    nt = None if kind == "tsm" else (6 if space == SPATIAL_POSE else 3)
    return serial_run(chain, None, record, bounds_params(cfg), q0=Q0, chain_hat=chain if chain_hat is None else
                      chain_hat, trajectory=circle_around(chain, Q0), t_final=t_final, space=space,
                      friction=friction, dt=dt, control_period=dt, nt=nt)


def late(result, t0):
    rec = result.recording
    return rec.e[rec.t >= t0]


def test_a_planar_4r_tracks_the_circle_at_a_constant_angle():
    T = 4.0
    res = tp.simulate({"robot": {"kind": "planar", "links": LINKS4}, "task": {"kind": "pose"},
                       "trajectory": {"kind": "circle", "phi": 0.3}, "uncertainty": {"bounds": {}},
                       "controller": {"kind": "tsm", "switching": "implicit"}, "simulation": {"t_final": T},
                       "evaluation": {"torque_window": [0.5, T], "error_window": [3.0, T]}})
    assert res.status == "ok" and res.e.shape == (len(res.t), 4)
    np.testing.assert_allclose(res.e[0, :3], [0.86 - 0.55, -0.4 - 0.4, 0.0 - 0.3], atol=1e-12)  # q(0)'s angle is 0
    window = res.t >= 3.0
    assert np.abs(res.e[window, :2]).max() < 2e-3  # measured 8.9e-4 m
    assert np.abs(res.e[window, 2]).max() < 1e-3  # measured 6.2e-5 rad
    assert res.metrics()["max_abs_ee"] == pytest.approx(np.abs(res.e[window, :2]).max())  # its position rows
    assert np.abs(res.v[window]).max() < 50.0  # no chattering (measured 10 N m)


def test_a_spatial_7r_tracks_the_lifted_circle_as_a_position_task():
    res = simulate_serial(spatial_run("tsm", SPATIAL_POSITION, 3.0, switching="implicit"))
    assert res.status == "ok"
    assert np.abs(late(res, 0.0)[0, :3]).max() == pytest.approx(0.15)
    assert np.abs(late(res, 2.5)[:, :3]).max() < 1e-4  # measured 4.7e-4 over [2, 3] s, 1.2e-7 over [3, 4]
    assert np.abs(late(res, 2.5)[:, 3:]).max() < 1e-4  # e^a, 4 components


def test_a_spatial_7r_tracks_the_lifted_circle_and_an_orientation_as_a_pose_task():
    res = simulate_serial(spatial_run("tsm", SPATIAL_POSE, 3.0, switching="implicit"))
    assert res.status == "ok"
    e0 = late(res, 0.0)[0]
    assert np.linalg.norm(e0[3:6]) == pytest.approx(2 * np.sin(0.15), rel=1e-9)  # 0.3 rad off: 2 sin(theta/2)
    assert np.abs(late(res, 2.5)[:, :3]).max() < 3e-3  # measured 8.3e-4 m over [2, 3] s
    assert np.abs(late(res, 2.5)[:, 3:6]).max() < 5e-3  # measured 2.7e-3 over [2, 3] s, 1.1e-4 over [3, 4]


# --- one step of the baselines against numpy --------------------------------------------------


def _error_map(R, R_d):
    """E = eta I - S(eps) of R R_d^T from its angle and axis (independent of model.orientation's Shepperd)."""
    R_e = R @ R_d.T
    theta = np.arccos(np.clip((np.trace(R_e) - 1) / 2, -1, 1))
    k = np.array([R_e[2, 1] - R_e[1, 2], R_e[0, 2] - R_e[2, 0], R_e[1, 0] - R_e[0, 1]]) / (2 * np.sin(theta))
    eta, eps = np.cos(theta / 2), np.sin(theta / 2) * k
    return eta * np.eye(3) - np.array([[0, -eps[2], eps[1]], [eps[2], 0, -eps[0]], [-eps[1], eps[0], 0]])


def _pinv(J, mu2, y):
    return J.T @ np.linalg.solve(J @ J.T + mu2 * np.eye(J.shape[0]), y)


def _oracle(kind, run, work, t):
    """The baseline's torque in numpy, from the sensor's e, e-dot, pdd in ``work`` after the step."""
    chain, hat, g, obj = run.chain, run.chain_hat, run.ctl, run.objective
    m, rows, q, qd = obj.m, list(obj.rows), work.q.copy(), work.qd.copy()
    e, ed, pdd = work.e[:m].copy(), work.ed[:m].copy(), work.pdd[:m].copy()
    J6, Jdq6 = (x.copy() for x in se.jacobians(hat, q, qd)[:2])
    d = desired_pose(run.traj_kind, run.traj_params, t)
    D = np.eye(m)
    if m == 6:
        D[3:, 3:] = _error_map(se.frames(hat, q)[2], d["R"])
    K, grad = J6[rows], obj.cK * (q - obj.q_rest)
    if kind == "osc":
        J_e = D @ K
        a = _pinv(J_e, g.mu2, pdd - g.Kd * ed - g.Kp * e - D @ Jdq6[rows])
        xi = -g.Kdn * qd - g.kA * grad
        return se.inverse_dynamics(chain, q, qd, a + xi - _pinv(J_e, g.mu2, J_e @ xi))
    twist = np.concatenate([d["v"], d["omega"]])[rows] if m == 6 else np.array([*d["v"][:2], d["phi"][1]])
    accel = np.concatenate([d["a"], d["omega_dot"]])[rows] if m == 6 else np.array([*d["a"][:2], d["phi"][2]])
    qd_d = _pinv(K, g.mu2, twist)
    qdd_d = _pinv(K, g.mu2, accel - se.jacobians(hat, q, qd_d)[1][rows])
    ff = se.inverse_dynamics(chain, q, qd_d, qdd_d)
    fb = (D @ K).T @ (g.Kp * e + g.Kv * ed)
    return ff - fb - g.Kq * (qd - qd_d) - (g.k_null * grad - _pinv(K, g.mu2, K @ (g.k_null * grad)))


def _planar_pose_run(kind):
    run, _ = serial_run_from_config({"robot": {"kind": "planar", "links": LINKS4}, "task": {"kind": "pose"},
                                     "trajectory": {"kind": "circle", "phi": 0.3, "turning": True},
                                     "uncertainty": {"X_hat": [0.42, 0.35, 0.31, 0.19]},
                                     "controller": {"kind": kind, "pseudo_inverse": "damped", "mu": 0.02}})
    return run


@pytest.mark.parametrize("kind", ["osc", "jt_pd"])
@pytest.mark.parametrize("task", ["spatial_pose", "planar_pose"])
def test_one_step_of_each_baseline_is_its_law_written_out(kind, task, rng):
    if task == "spatial_pose":
        run = spatial_run(kind, SPATIAL_POSE, 1.0, chain_hat=arm7(1.03))
    else:
        run = _planar_pose_run(kind)
    step = {"osc": osc_law.serial_step, "jt_pd": jt_pd_law.serial_step}[kind]
    work, n = serial_work(run), run.chain.n
    worst = 0.0
    for _ in range(20):
        work.q[:] = run.q_init + rng.uniform(-0.3, 0.3, n)
        work.qd[:] = rng.uniform(-1.0, 1.0, n)
        t = rng.uniform(0.0, 5.0)
        control_step_into(step, run, work, t)
        v = _oracle(kind, run, work, t)
        worst = max(worst, float(np.abs(work.v - v).max() / np.abs(v).max()))
        np.testing.assert_array_equal(work.s[:run.objective.m], work.ed[:run.objective.m])  # what it shows as s
    assert worst < 1e-10


@pytest.mark.slow
@pytest.mark.slow
def test_osc_tracks_the_spatial_pose_up_to_the_friction_it_does_not_model():
    """osc's model is M, C, G: the friction (2.3) of the wrist (M_77 = 1.5e-3 kg m^2) is a task-space acceleration
    disturbance J M^-1 tau_f that the PD of the task acceleration holds off at about that over K_p. Without friction
    the pose is tracked to 1e-9; with it, 4 times K_p brings the orientation error to under 0.4 times."""
    def late_error(**kw):
        res = simulate_serial(spatial_run("osc", SPATIAL_POSE, 3.0, **kw), kind="osc")
        assert res.status == "ok"
        return np.abs(late(res, 2.5)[:, :3]).max(), np.abs(late(res, 2.5)[:, 3:6]).max()

    assert max(late_error(friction=(0.0,) * 5)) < 1e-8  # measured 3.3e-10 m, 6.2e-10
    position, orientation = late_error()  # measured 6.3e-5 m, 7.0e-3 (2 sin(theta/2): 0.8 degrees)
    stiff_position, stiff_orientation = late_error(K_p=1.2e5)  # measured 1.4e-5 m, 2.2e-3
    assert position < 1e-4 and stiff_position < 0.4 * position and stiff_orientation < 0.4 * orientation


@pytest.mark.slow
def test_jt_pd_tracks_the_spatial_pose_within_its_sampled_data_damping_limit():
    """jt_pd's damping of the last joint, K_v (its orientation row, z_7 a unit column) + K_q, held over a control
    period h on M_77 = 1.5e-3 kg m^2, contracts qd_7 by 1 - (K_v + K_q) h / M_77 per period: with the default gains
    that is 2.07 at h = 1e-5 s (past 2: the run diverges) and 1.03 at h = 5e-6 s, where the pose is tracked."""
    M77 = se.mass_matrix(arm7(), Q0)[6, 6]
    ctl = RunConfig.model_validate({"controller": {"kind": "jt_pd"}}).controller
    ratio = (ctl.K_v + ctl.K_q) / M77
    assert ratio * 1e-5 > 2.0 > ratio * 5e-6
    assert simulate_serial(spatial_run("jt_pd", SPATIAL_POSE, 0.1), kind="jt_pd").status == "diverged"
    res = simulate_serial(spatial_run("jt_pd", SPATIAL_POSE, 3.0, dt=5e-6), kind="jt_pd")
    assert res.status == "ok"
    assert np.abs(late(res, 2.5)[:, :3]).max() < 2e-4  # measured 6.1e-5 m
    assert np.abs(late(res, 2.5)[:, 3:6]).max() < 1e-4  # measured 2.3e-5


def test_the_computed_bounds_and_the_audit_follow_the_pose_task():
    """Theorem 1's bounds estimated for the planar pose (sim.bounds_estimate: its reference motion is the A-optimal
    exact tracker of the pose, e = 0 along it) and the audit of a short run read the pose task's rows."""
    spec = {"robot": {"kind": "planar", "links": LINKS4}, "task": {"kind": "pose"},
            "trajectory": {"kind": "circle", "phi": 0.3, "turning": True}, "uncertainty": {"bounds": "computed"},
            "controller": {"kind": "tsm", "switching": "implicit"}, "simulation": {"t_final": 0.2},
            "evaluation": {"torque_window": [0.0, 0.2], "error_window": [0.1, 0.2]}}
    cfg = RunConfig.model_validate(spec)
    chain, _ = true_chain(cfg)
    obj = run_objective(cfg, chain)
    kind, params = task_trajectory(cfg, chain)
    path = reference_postures(chain, obj, cfg.robot.q_init, (kind, params), 2.0, n_path=5)[-5:]
    task = TaskAt(chain, obj, True)
    for t, q in zip(np.linspace(0.0, 2.0, 5), path, strict=True):
        e, _ = task.error(np.ascontiguousarray(q), desired_task(kind, tuple(params), float(t)))
        np.testing.assert_allclose(e, 0.0, atol=1e-10)  # (x, y, phi) on the circle at the turning angle, e^a = 0
    bounds = computed_bounds(cfg).values()
    assert all(np.isfinite(v) and v >= 0.0 for v in bounds.values()) and bounds["a"] > 0.0
    res = tp.simulate(cfg)
    audit = res.diagnostics()
    assert res.status == "ok" and all(np.isfinite(audit["lambda_min"]))
