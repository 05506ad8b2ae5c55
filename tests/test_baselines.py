"""The task-space baselines osc and jt_pd (issue 11): their laws against numpy, and their closed loops.

Oracles: numpy's pseudo-inverse, finite differences of the Jacobian, the allocating dynamics of
model/dynamics.py (M, C, G; checked against Pinocchio in test_pinocchio.py) and, for the closed
loop, the analytic solution of e'' + K_d e' + K_p e = 0 that an exact computed torque produces.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import CK, Q0, X_N, Y_N

from tsm_pipeline import simulate
from tsm_pipeline.config.schemas import RunConfig, as_config
from tsm_pipeline.control.jt_pd import jt_pd_law
from tsm_pipeline.control.osc import osc_law
from tsm_pipeline.control.redundancy import (
    jacobian_rate_times,
    model_torque,
    null_project,
    pinv_times,
    pseudo_inverse,
)
from tsm_pipeline.controllers.jt_pd import JtPd
from tsm_pipeline.controllers.osc import Osc
from tsm_pipeline.model import dynamics as dyn
from tsm_pipeline.model import kinematics as kin
from tsm_pipeline.model.kinematics import link_trig, tail_sums
from tsm_pipeline.model.records import vec
from tsm_pipeline.sim.compile import compile_config

X_HAT = np.array([0.5, 0.28, 0.35])  # Section 4's estimate
NO_FRICTION = {"d0": 0.0, "d1": 0.0, "d2": 0.0, "d3": 0.0, "d4": 0.0}
EXACT = {"X_hat": tuple(X_N), "friction": NO_FRICTION}  # X_hat = X, Y_hat = Y (default), no friction


def horizon(t_final: float) -> dict:
    """A run of ``t_final`` seconds with its metric windows over the whole run."""
    return {"simulation": {"t_final": t_final},
            "evaluation": {"torque_window": [0, t_final], "error_window": [0, t_final]}}


def _tails(q, X):
    return tail_sums(link_trig(vec(q)), vec(X))


def _jdot(q, u, X, eps=1e-6):
    """dJ/dt along the joint velocity u, by central differences of the end-effector Jacobian."""
    return (kin.jacobian(q + eps * u, X) - kin.jacobian(q - eps * u, X)) / (2 * eps)


def _random_state(rng):
    return Q0 + rng.normal(0, 0.3, 3), rng.normal(0, 0.8, 3)


# --- redundancy resolution ----------------------------------------------------------------------


@pytest.mark.parametrize("mu", [0.0, 0.05])
def test_pseudo_inverse_matches_numpy(mu, rng):
    """J# = J^T (J J^T + mu^2 I)^-1: numpy's Moore-Penrose inverse for mu = 0."""
    for _ in range(20):
        q, _ = _random_state(rng)
        J = kin.jacobian(q, X_HAT)
        y = rng.normal(0, 1, 2)
        expected = np.linalg.pinv(J) @ y if mu == 0 else J.T @ np.linalg.solve(J @ J.T + mu**2 * np.eye(2), y)
        got = pinv_times(pseudo_inverse(_tails(q, X_HAT), mu**2), vec(y))
        np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-12)


def test_null_projection_is_invisible_to_the_task_and_idempotent(rng):
    for _ in range(20):
        q, _ = _random_state(rng)
        pinv = pseudo_inverse(_tails(q, X_HAT), 0.0)
        xi = rng.normal(0, 1, 3)
        n = np.array(null_project(pinv, vec(xi)))
        np.testing.assert_allclose(kin.jacobian(q, X_HAT) @ n, 0.0, atol=1e-12)
        np.testing.assert_allclose(null_project(pinv, vec(n)), n, atol=1e-12)
        np.testing.assert_allclose(n, (np.eye(3) - np.linalg.pinv(kin.jacobian(q, X_HAT)) @ kin.jacobian(q, X_HAT))
                                   @ xi, atol=1e-12)


def test_jacobian_rate_matches_finite_differences(rng):
    for _ in range(20):
        q, u = _random_state(rng)
        w = rng.normal(0, 1, 3)
        np.testing.assert_allclose(jacobian_rate_times(_tails(q, X_HAT), vec(u), vec(w)), _jdot(q, u, X_HAT) @ w,
                                   rtol=1e-7, atol=1e-9)


def test_model_torque_is_the_inverse_dynamics_without_friction(rng):
    """M a + C(q, u) w + G from the kernels equals the allocating M, C, G of model/dynamics.py."""
    for _ in range(20):
        q, u = _random_state(rng)
        w, a = rng.normal(0, 1, 3), rng.normal(0, 3, 3)
        expected = dyn.mass_matrix(q, Y_N) @ a + dyn.coriolis_matrix(q, u, Y_N) @ w + dyn.gravity(q, Y_N)
        np.testing.assert_allclose(model_torque(vec(q), vec(u), vec(w), vec(a), vec(Y_N)), expected, rtol=1e-12)


# --- the laws at one instant --------------------------------------------------------------------


def _records(controller: dict, **unc):
    run = compile_config(as_config({"controller": controller, "uncertainty": unc}))
    return run, run.model.objective


def _osc_numpy(q, qd, e, ed, pdd, X, Y, Kp, Kd, Kdn, kA, torque_null=False):
    """The osc law of control/osc.py, written with numpy (pinv, finite-difference J-dot, allocating M, C, G)."""
    J = kin.jacobian(q, X)
    Jp = np.linalg.pinv(J)
    P = np.eye(3) - Jp @ J
    xdd_r = pdd - Kd * ed - Kp * e
    a = Jp @ (xdd_r - _jdot(q, qd, X) @ qd)
    xi = -Kdn * qd - kA * CK * (q - Q0)
    M, h, G = dyn.mass_matrix(q, Y), dyn.coriolis_matrix(q, qd, Y) @ qd, dyn.gravity(q, Y)
    return M @ a + h + G + P @ xi if torque_null else M @ (a + P @ xi) + h + G


@pytest.mark.parametrize("null_space", ["acceleration", "torque"])
def test_osc_law_matches_numpy(null_space, rng):
    gains = {"K_p": 300.0, "K_d": 35.0, "K_dn": 4.0, "k_A": 200.0}
    run, obj = _records({"kind": "osc", "null_space": null_space, **gains})
    assert isinstance(run.ctl, Osc)
    for _ in range(10):
        q, qd = _random_state(rng)
        e, ed, pdd = rng.normal(0, 0.05, 2), rng.normal(0, 0.1, 2), rng.normal(0, 0.2, 2)
        v = osc_law(vec(q), vec(qd), (*e, 0.0), (*ed, 0.0), vec(pdd), _tails(q, X_HAT), run.ctl, obj)
        expected = _osc_numpy(q, qd, e, ed, pdd, X_HAT, Y_N, *gains.values(), torque_null=null_space == "torque")
        np.testing.assert_allclose(v, expected, rtol=1e-7, atol=1e-7)


def test_osc_with_zero_gains_is_the_computed_torque_of_the_desired_acceleration(rng):
    """Zero gains, exact model: v = M qdd_r + C qd + G with qdd_r = J# (p_d'' - J-dot qd), independent of e."""
    run, obj = _records({"kind": "osc"}, **EXACT)
    zero = run.ctl._replace(Kp=0.0, Kd=0.0, Kdn=0.0, kA=0.0)
    for _ in range(10):
        q, qd = _random_state(rng)
        pdd = rng.normal(0, 0.2, 2)
        e, ed = (*rng.normal(0, 0.1, 2), 0.0), (*rng.normal(0, 0.1, 2), 0.0)
        v = osc_law(vec(q), vec(qd), e, ed, vec(pdd), _tails(q, X_N), zero, obj)
        J = kin.jacobian(q, X_N)
        qdd_r = np.linalg.pinv(J) @ (pdd - _jdot(q, qd, X_N) @ qd)
        np.testing.assert_allclose(v, dyn.inverse_dynamics(q, qd, qdd_r, Y_N, np.zeros(5), Q0), rtol=1e-7, atol=1e-7)


def test_damped_osc_differs_from_exact_by_the_damping():
    run, obj = _records({"kind": "osc", "pseudo_inverse": "damped", "mu": 0.1})
    exact = _records({"kind": "osc"})[0].ctl
    assert run.ctl.mu2 == pytest.approx(0.01) and exact.mu2 == 0.0
    args = (vec(Q0), (0.1, 0.2, 0.3), (0.01, 0.02, 0.0), (0.0, 0.1, 0.0), (0.1, 0.0), _tails(Q0, X_HAT))
    assert np.abs(np.subtract(osc_law(*args, run.ctl, obj), osc_law(*args, exact, obj))).max() > 1.0


def _jt_pd_numpy(q, qd, e, ed, pt, X, Y, Kp, Kv, Kq, kN):
    """The jt_pd law of control/jt_pd.py, written with numpy."""
    _, ped, pedd = pt
    J = kin.jacobian(q, X)
    Jp = np.linalg.pinv(J)
    qd_d = Jp @ ped
    qdd_d = Jp @ (pedd - _jdot(q, qd_d, X) @ qd_d)
    ff = dyn.mass_matrix(q, Y) @ qdd_d + dyn.coriolis_matrix(q, qd_d, Y) @ qd_d + dyn.gravity(q, Y)
    P = np.eye(3) - Jp @ J
    return ff - J.T @ (Kp * e + Kv * ed) - Kq * (qd - qd_d) - P @ (kN * CK * (q - Q0))


def test_jt_pd_law_matches_numpy(rng):
    gains = {"K_p": 3000.0, "K_v": 80.0, "K_q": 2.0, "k_N": 50.0}
    run, obj = _records({"kind": "jt_pd", **gains})
    assert isinstance(run.ctl, JtPd)
    for _ in range(10):
        q, qd = _random_state(rng)
        e, ed = rng.normal(0, 0.05, 2), rng.normal(0, 0.1, 2)
        pt = (np.zeros(2), rng.normal(0, 0.2, 2), rng.normal(0, 0.2, 2))
        v = jt_pd_law(vec(q), vec(qd), (*e, 0.0), (*ed, 0.0), tuple(vec(p) for p in pt), _tails(q, X_HAT), run.ctl,
                      obj)
        np.testing.assert_allclose(v, _jt_pd_numpy(q, qd, e, ed, pt, X_HAT, Y_N, *gains.values()), rtol=1e-7,
                                   atol=1e-7)


def test_jt_pd_with_zero_gains_at_a_set_point_is_gravity_compensation(rng):
    """At a set point the feed-forward vanishes: with zero gains v = G_hat(q), whatever e and qd are."""
    run, obj = _records({"kind": "jt_pd"})
    zero = run.ctl._replace(Kp=0.0, Kv=0.0, Kq=0.0, k_null=0.0)
    for _ in range(10):
        q, qd = _random_state(rng)
        pt = (vec(rng.normal(0, 1, 2)), (0.0, 0.0), (0.0, 0.0))
        v = jt_pd_law(vec(q), vec(qd), (0.3, -0.2, 0.0), (1.0, 2.0, 0.0), pt, _tails(q, X_HAT), zero, obj)
        np.testing.assert_allclose(v, dyn.gravity(q, Y_N), rtol=1e-12)


def test_baselines_use_the_estimated_dynamics():
    """Y_hat's first nine entries are the model of osc and jt_pd; null means the true Y."""
    y_hat = tuple(1.1 * np.array([*Y_N, 0.0, 0.0]))
    for kind in ("osc", "jt_pd"):
        np.testing.assert_array_equal(_records({"kind": kind})[0].ctl.Y_hat, Y_N)
        np.testing.assert_allclose(_records({"kind": kind}, Y_hat=y_hat)[0].ctl.Y_hat, 1.1 * Y_N)


@pytest.mark.parametrize("kind", ["osc", "jt_pd"])
def test_each_baseline_controller_sees_only_the_estimated_model(kind, rng):
    """The wrappers osc_controller and jt_pd_controller hand X_hat and Y_hat to the laws: their torque is the
    numpy law on X_hat and Y_hat, it moves with X_hat and Y_hat, and it does not move with the true X and Y
    (what the controller sees comes in ``seen``; issue 20, a planted fault that survived the suite)."""
    from tsm_pipeline.control.jt_pd import jt_pd_controller
    from tsm_pipeline.control.osc import osc_controller
    from tsm_pipeline.control.tsm import Seen

    def torque(unc, robot=None, seen=None, pt=None):
        run = compile_config(as_config({"controller": {"kind": kind}, "uncertainty": unc, "robot": robot or {}}))
        trig = link_trig(vec(seen.q))
        if kind == "osc":
            return np.array(osc_controller(trig, seen, pt[2], run.model, run.ctl))
        return np.array(jt_pd_controller(trig, seen, pt, run.model, run.ctl))

    x_hat, y_hat = (0.45, 0.3, 0.33), tuple(0.9 * np.array([*Y_N, 2.0, 2.0]))
    for _ in range(5):
        q, qd = _random_state(rng)
        e, ed = rng.normal(0, 0.05, 2), rng.normal(0, 0.1, 2)
        pt = tuple(vec(rng.normal(0, 0.2, 2)) for _ in range(3))
        seen = Seen(vec(q), vec(qd), (*e, 0.0), (*ed, 0.0))
        v = torque({"X_hat": x_hat, "Y_hat": y_hat}, seen=seen, pt=pt)
        gains = {"osc": (3e4, 100.0, 20.0, 2000.0), "jt_pd": (1e5, 300.0, 10.0, 1000.0)}[kind]
        expected = (_osc_numpy(q, qd, e, ed, np.array(pt[2]), np.array(x_hat), 0.9 * Y_N, *gains) if kind == "osc"
                    else _jt_pd_numpy(q, qd, e, ed, tuple(map(np.array, pt)), np.array(x_hat), 0.9 * Y_N, *gains))
        np.testing.assert_allclose(v, expected, rtol=1e-6, atol=1e-6)
        true_moved = torque({"X_hat": x_hat, "Y_hat": y_hat}, {"X": (0.42, 0.34, 0.31),
                                                              "dynamics": {"Y": tuple(1.2 * Y_N)}}, seen, pt)
        np.testing.assert_array_equal(true_moved, v)
        assert np.abs(torque({"X_hat": (0.5, 0.28, 0.35), "Y_hat": y_hat}, seen=seen, pt=pt) - v).max() > 1e-3
        assert np.abs(torque({"X_hat": x_hat, "Y_hat": tuple(1.1 * np.array([*Y_N, 2.0, 2.0]))}, seen=seen,
                             pt=pt) - v).max() > 1e-3


# --- closed loops -------------------------------------------------------------------------------


def test_osc_with_the_exact_model_tracks_the_circle_as_a_linear_system():
    """X_hat = X, Y_hat = Y, no friction: e'' + K_d e' + K_p e = 0, so e(t) = (e0 + (e0' + w e0) t) exp(-w t)
    for K_p = w^2, K_d = 2 w, and max |e^e| < 1e-6 m after 1 s at h = 1e-5 s (issue 11)."""
    w = 20.0
    r = simulate({"controller": {"kind": "osc", "K_p": w * w, "K_d": 2 * w}, "uncertainty": EXACT,
                  "simulation": {"t_final": 1.5},
                  "evaluation": {"torque_window": [0, 1.5], "error_window": [0, 1.5]}})
    assert r.status == "ok"
    e0, ed0 = np.array([0.11, -0.8]), np.array([0.0, -0.15])  # Section 4's e(0), e'(0)
    t = r.t[:, None]
    analytic = (e0 + (ed0 + w * e0) * t) * np.exp(-w * t)
    assert np.abs(r.e[:, :2] - analytic).max() < 2e-4  # the zero-order hold's O(h) on a 0.8 m transient
    late = r.t >= 1.0
    assert np.abs(r.e[late, :2]).max() < 1e-6


def test_osc_torque_level_null_space_still_tracks():
    """Not dynamically consistent (J M^-1 P xi != 0), but the task feedback rejects it."""
    r = simulate({"controller": {"kind": "osc", "null_space": "torque", "K_dn": 5.0, "k_A": 50.0},
                  "uncertainty": EXACT, "simulation": {"t_final": 3.0},
                  "evaluation": {"torque_window": [0, 3.0], "error_window": [0, 3.0]}})
    assert r.status == "ok"
    assert 0 < np.abs(r.e[r.t >= 2.0, :2]).max() < 1e-4


def test_jt_pd_regulates_to_a_set_point_with_the_wrong_kinematics():
    """Cheah et al.: with J_hat from X_hat != X the end effector still reaches the set point; at rest the
    range part J_hat^T K_p e and the null-space part P k_N grad A of the torque must vanish apart, so e = 0."""
    target = (0.55, 0.4)
    r = simulate({"controller": {"kind": "jt_pd"}, "uncertainty": {"friction": NO_FRICTION},
                  "trajectory": {"kind": "setpoint", "point": target}, "simulation": {"t_final": 6.0},
                  "evaluation": {"torque_window": [0, 6.0], "error_window": [0, 6.0]}})
    assert r.status == "ok"
    assert np.abs(r.e[0, :2]).max() > 0.5
    assert np.abs(r.e[r.t >= 5.0, :2]).max() < 1e-6


@pytest.mark.parametrize("kind", ["osc", "jt_pd"])
def test_baselines_see_through_the_same_differentiators_as_the_tsm(kind):
    """velocities: differentiator feeds them z1, the Levant estimate of e-dot (3.28), recorded in s: it chatters
    around the true e-dot by O(L h) (L = Lambda_max (||v|| + E) is large) and is unbiased over 0.1 s."""
    r = simulate({"controller": {"kind": kind, "velocities": "differentiator"}, "simulation": {"t_final": 3.0},
                  "evaluation": {"torque_window": [0, 3.0], "error_window": [0, 3.0]}})
    assert r.status == "ok" and r.s.shape[1] == 2 and r.e_hat.shape[1] == 2
    late = r.t >= 2.0
    d = r.s[late] - np.gradient(r.e[:, :2], r.t, axis=0)[late]
    assert 1e-3 < np.abs(d).max() < 0.1
    assert np.abs(d[: d.shape[0] // 100 * 100].reshape(-1, 100, 2).mean(axis=1)).max() < 1e-2
    assert np.abs(r.e[late, :2]).max() < 5e-3


# --- schemas ------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind, field", [("osc", "K_p"), ("osc", "K_d"), ("jt_pd", "K_p"), ("jt_pd", "K_v"),
                                         ("osc", "mu")])
def test_main_gains_must_be_positive(kind, field):
    with pytest.raises(ValueError, match=f"controller.{kind}.{field}"):
        RunConfig.model_validate({"controller": {"kind": kind, field: 0.0}})


@pytest.mark.parametrize("kind, field", [("osc", "K_p"), ("osc", "k_A"), ("jt_pd", "K_v"), ("jt_pd", "K_q")])
@pytest.mark.parametrize("value", [math.inf, math.nan, -1.0])
def test_gains_must_be_finite_and_not_negative(kind, field, value):
    with pytest.raises(ValueError, match=f"controller.{kind}.{field}"):
        RunConfig.model_validate({"controller": {"kind": kind, field: value}})


@pytest.mark.parametrize("kind", ["osc", "jt_pd"])
def test_unknown_gain_is_an_error(kind):
    with pytest.raises(ValueError, match="K_i"):
        RunConfig.model_validate({"controller": {"kind": kind, "K_i": 1.0}})


# --- the continuous-time closed loop (sim/reference.py) -----------------------------------------

STEPS = (2e-5, 1e-5, 5e-6)  # s


@pytest.fixture(scope="module", params=["osc", "jt_pd"])
def ivp_runs(request):
    """q(0.05 s) of solve_ivp's continuous loop (RK45, rtol 1e-10) and of the simulator at three steps."""
    from tsm_pipeline.sim.reference import solve_reference

    controller = {"kind": request.param}
    windows = {"torque_window": [0, 0.05], "error_window": [0, 0.05]}
    ref = solve_reference({"controller": controller, "evaluation": windows}, t_final=0.05, t_eval=[0.05],
                          rtol=1e-10, atol=1e-12)
    assert ref.success, ref.message
    q = {h: simulate({"controller": controller, "simulation": {"t_final": 0.05, "dt": h, "control_period": h,
                                                                "record_period": 0.005},
                      "evaluation": {"torque_window": [0, 0.05], "error_window": [0, 0.05]}}).q[-1] for h in STEPS}
    return ref.q[-1], q


def test_simulator_converges_to_the_continuous_loop_at_first_order(ivp_runs):
    """The zero-order hold is the only difference: the error halves with h (order 1), and Richardson's
    2 q(h) - q(2h) removes most of it (a model mismatch between loop and reference would survive both). The
    constant is large (21 rad/s for osc, 480 rad/s for jt_pd at the tuned gains): stiff task-space gains."""
    q_ref, q = ivp_runs
    err = np.array([np.abs(q[h] - q_ref).max() for h in STEPS])
    orders = np.log2(err[:-1] / err[1:])
    assert np.all((orders > 0.9) & (orders < 1.1)), (err, orders)
    richardson = np.abs(2 * q[STEPS[2]] - q[STEPS[1]] - q_ref).max()
    assert richardson < 0.25 * err[2], (richardson, err)


def test_the_readme_states_the_default_gains_of_the_baselines():
    """The README's baseline table: each `{kind: ...}` row validates, and its tuned gains are the schema defaults."""
    import re
    from pathlib import Path

    import yaml

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    rows = re.findall(r"^\| [^(|][^|]* \| `(\{kind: (?:osc|jt_pd)\})` \| [^|]+ \| ([^|]+) \|$", readme, re.MULTILINE)
    assert len(rows) == 2
    for spec, gains in rows:
        ctl = RunConfig.model_validate({"controller": yaml.safe_load(spec)}).controller
        stated = dict(re.findall(r"(K_\w+|k_\w+) = ([0-9.e+-]+)", gains))
        assert len(stated) == 4
        assert {k: float(v) for k, v in stated.items()} == {k: getattr(ctl, k) for k in stated}
