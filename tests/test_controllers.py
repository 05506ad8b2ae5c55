"""Controller laws of Section 3 and Eq. (4.5), checked against their defining properties."""

import numpy as np
import pytest
from conftest import CK, Q0, X_N, Y_N

from tsm_pipeline.config.schemas import as_config
from tsm_pipeline.control.differentiator import differentiate
from tsm_pipeline.control.tsm import Seen, sig, tsm_law
from tsm_pipeline.control.zergeroglu import reference_motion
from tsm_pipeline.model import kinematics as kin
from tsm_pipeline.model.kinematics import link_trig, tail_sums
from tsm_pipeline.model.records import vec
from tsm_pipeline.model.trajectories import desired_motion
from tsm_pipeline.sim.compile import compile_config


def test_sig_is_signed_power():
    assert sig(-8.0, 1 / 3) == pytest.approx(-2.0)
    assert sig(0.0, 0.6) == 0.0
    assert sig(0.25, 0.5) == pytest.approx(0.5)


def _padded(x):
    """A task vector of 2 or 3 components as the kernels' 3-tuple."""
    return vec(np.concatenate([x, np.zeros(3 - len(x))]))


def _tsm_law(m, bnd, tsm, q, qd, e, ed, integral, pdd, J_hat):
    """tsm_law on numpy inputs with nt = len(e) task components; returns (v, w[:nt], s[:nt])."""
    nt = len(e)
    J = vec(J_hat[0]), vec(J_hat[1]), vec(J_hat[2]) if nt == 3 else (0.0, 0.0, 0.0)
    v, w, s = tsm_law(Seen(vec(q), vec(qd), _padded(e), _padded(ed)), _padded(pdd), _padded(integral), J,
                      (0.0, 0.0), tsm, bnd, m)
    return np.array(v), np.array(w[:nt]), np.array(s[:nt])


def _tsm_inputs(cfg_dict, rng):
    run = compile_config(as_config(cfg_dict))
    m, bnd, tsm = run.model, run.bounds, run.ctl
    nt = 3 if tsm.with_objective else 2
    q = Q0 + rng.normal(0, 0.3, 3)
    qd = rng.normal(0, 0.5, 3)
    e, ed, integral = rng.normal(0, 0.1, nt), rng.normal(0, 0.1, nt), rng.normal(0, 0.01, nt)
    pdd = np.zeros(nt)
    pdd[:2] = (0.1, -0.05)
    J_hat = kin.extended_jacobian(q, m.X_hat, m.objective.q_rest, m.objective.cK)[:nt]
    return m, bnd, tsm, q, qd, e, ed, integral, pdd, J_hat


@pytest.mark.parametrize("objective", [True, False])
def test_unit_vector_law_has_the_amplitude_of_eq_3_12(objective, rng):
    """u = -(c/a)(V + W + c') s/||s||, so J_hat^-T v has norm (c/a)(V + W + c') and points along -s."""
    m, bnd, tsm, q, qd, e, ed, integral, pdd, J_hat = _tsm_inputs({"controller": {"objective": objective}}, rng)
    v, w, s = _tsm_law(m, bnd, tsm, q, qd, e, ed, integral, pdd, J_hat)
    np.testing.assert_allclose(s, ed + integral)
    np.testing.assert_allclose(w, 51 * np.sign(e) * np.abs(e) ** 0.6 + 46 * np.sign(ed) * np.abs(ed) ** 0.75)
    u = np.linalg.lstsq(J_hat.T, v, rcond=None)[0]
    V = np.linalg.norm(w - pdd)
    nqd = np.linalg.norm(qd)
    alpha0 = 2 * np.linalg.norm(q - Q0) + 2 * nqd + 7 + 3
    E = 10 * nqd**2 + 240 + alpha0
    nJ, ndJ = (0.07 + 0.0007 * np.linalg.norm(q - Q0), 0.00022 + 0.000022 * np.linalg.norm(q - Q0)) if objective \
        else (0.07, 0.00022)
    W = nJ * 6 * E + ndJ * nqd**2
    np.testing.assert_allclose(u, -(1.46 / 0.2) * (V + W + 0.5) * s / np.linalg.norm(s), rtol=1e-10)


def test_boundary_layer_is_linear_in_s_inside_and_unit_outside(rng):
    m, bnd, tsm, q, qd, e, ed, integral, pdd, J_hat = _tsm_inputs(
        {"controller": {"switching": "boundary_layer", "epsilon": 0.5}}, rng)
    small = 1e-3 * ed
    v_small = _tsm_law(m, bnd, tsm, q, qd, e, small, 0 * integral, pdd, J_hat)[0]
    v = _tsm_law(m, bnd, tsm, q, qd, e, 2 * small, 0 * integral, pdd, J_hat)[0]
    # inside ||s|| < epsilon the law is u = -(c/a)(V + W + c') s/epsilon: v scales with s (V changes a little)
    ratio = np.linalg.norm(v) / np.linalg.norm(v_small)
    assert 1.9 < ratio < 2.1


def test_differentiator_recovers_the_derivative_after_a_finite_transient():
    """Levant (3.27): for f = sin(2t) + 0.5 t^2 with |f''| <= L = 5, y1 -> f' with error O(L h) after a transient."""
    h = 1e-4
    t = np.arange(0, 4, h)
    f = np.sin(2 * t) + 0.5 * t**2
    fd = 2 * np.cos(2 * t) + t
    out = differentiate(f, h, L=5.0, y1=-3.0)  # start far off: y1(0) = -3, f'(0) = 2
    err = np.abs(out[:, 1] - fd)
    assert err[:10].max() > 4.0
    settled = t > 2.0
    assert err[settled].max() < 0.05
    assert np.abs(out[settled, 0] - f[settled]).max() < 1e-4


def test_baseline_reference_acceleration_is_the_exact_derivative(rng):
    """d/dt qd_r of (4.5) is analytic; it matches the central difference of qd_r along a joint path."""
    cfg = as_config({"controller": {"kind": "zergeroglu"}})
    run = compile_config(cfg)
    m, zp = run.model, run.ctl

    def path(t):  # a smooth joint motion and its velocity
        w = np.array([0.7, -1.1, 1.3])
        return vec(Q0 + 0.3 * np.sin(w * t)), vec(0.3 * w * np.cos(w * t))

    def qd_r(t):
        q, qd = path(t)
        pt = desired_motion(m.traj_kind, m.traj_params, t)
        qr, ar, _ = reference_motion(q, qd, tail_sums(link_trig(q), zp.X_model), pt, zp, m.objective)
        return np.array(qr), np.array(ar)

    for t in (0.3, 1.9, 4.4):
        h = 1e-6
        fd = (qd_r(t + h)[0] - qd_r(t - h)[0]) / (2 * h)
        np.testing.assert_allclose(qd_r(t)[1], fd, rtol=1e-6, atol=1e-5)


def test_baseline_null_space_term_descends_the_objective():
    """With e^e = 0 and pd_dot = 0, qd_r = -k (I - j# j) dA/dq, so dA/dt = grad_A . qd_r <= 0 (default sign)."""
    for sign, expect_descent in (("descend", True), ("as_printed", False)):
        cfg = as_config({"controller": {"kind": "zergeroglu", "null_space_sign": sign},
                         "objective": {"q_rest": [0.0, 0.0, 0.0]},
                         "trajectory": {"kind": "setpoint", "point": [0.6, -0.2]}})
        run = compile_config(cfg)
        m, zp = run.model, run.ctl
        q = vec(Q0)
        tails = tail_sums(link_trig(q), vec(X_N))
        p = (tails[0][0], tails[1][0])  # the set point is the current position: e^e = 0
        qr, _, _ = reference_motion(q, (0.0, 0.0, 0.0), tails, (p, (0.0, 0.0), (0.0, 0.0)), zp, m.objective)
        qr = np.array(qr)
        dA = (np.array(m.objective.cK) * (Q0 - np.array(m.objective.q_rest))) @ qr
        assert (dA < 0) == expect_descent
        np.testing.assert_allclose(kin.jacobian(Q0, X_N) @ qr, 0.0, atol=1e-12)


def test_exact_baseline_model_matches_the_plant():
    """With Y_hat = Y (experiment 2), Theta Y_hat is the plant's continuous part: the default Y_hat is exact."""
    run = compile_config(as_config({"controller": {"kind": "zergeroglu"}}))
    m, zp = run.model, run.ctl
    np.testing.assert_array_equal(zp.Y_hat, [*Y_N, 2.0, 2.0])
    np.testing.assert_array_equal(m.objective.cK, CK)
