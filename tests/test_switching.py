"""Implicit Euler switching (Acary & Brogliato 2010): the set-valued sign solved at the next step is the
boundary layer of (3.23) with epsilon_k = h b g_k; on the scalar plant x' = u + d it reaches its fixed
point in finitely many steps and then holds u = -d exactly, where the explicit sign chatters."""

import numpy as np
import pytest
from conftest import Q0
from test_controllers import _tsm_inputs, _tsm_law

from tsm_pipeline.config.schemas import as_config
from tsm_pipeline.control.tsm import implicit_unit_scale
from tsm_pipeline.control.zergeroglu import reference_motion, zergeroglu_controller
from tsm_pipeline.controllers.tsm import nominal_input_gain as _nominal_input_gain
from tsm_pipeline.model.kinematics import link_trig, tail_sums
from tsm_pipeline.model.records import vec
from tsm_pipeline.model.trajectories import desired_motion
from tsm_pipeline.sim.compile import compile_config, model_params

ALPHA, D, H = 2.0, 0.7, 1e-3  # gain alpha > |d|, constant disturbance d, sampling period h [s]


def nominal_input_gain(cfg):
    """The TSM's nominal b of a configuration (``controllers.tsm.nominal_input_gain``)."""
    return _nominal_input_gain(cfg, model_params(cfg))


def _scalar_plant(law, n=400, x0=0.25, d_in_prediction=False):
    """x_(k+1) = x_k + h (u_k + d) (exact for x' = u + d under the held u_k); returns x_k, u_k."""
    x, xs, us = x0, [], []
    for _ in range(n):
        seen = x + H * D if d_in_prediction else x
        u = law(seen)
        xs.append(x)
        us.append(u)
        x = x + H * (u + D)
    return np.array(xs), np.array(us)


def _implicit(x):
    """u in -alpha Sgn(x~) at x~ = x + h u: implicit_unit_scale with b = 1."""
    return implicit_unit_scale(abs(x), ALPHA, H) * x


def test_implicit_sign_reaches_its_fixed_point_in_finitely_many_steps_and_holds_u_equal_minus_d():
    """With d unknown (left explicit) the state reaches x = h d after finitely many steps and stays there
    exactly; the control is then exactly -d: no chattering. The reaching phase moves at rate alpha - d."""
    xs, us = _scalar_plant(_implicit)
    k = int(np.argmax(np.abs(xs - H * D) <= 1e-15))
    assert 0 < k <= int(np.ceil(0.25 / (H * (ALPHA - D)))) + 2  # finite reaching time x0 / (alpha - d)
    np.testing.assert_allclose(xs[k:], H * D, rtol=1e-12, atol=0)
    np.testing.assert_allclose(us[k + 1:], -D, rtol=1e-12, atol=0)
    assert np.ptp(us[k + 1:]) <= 1e-15


def test_implicit_sign_with_the_disturbance_in_its_prediction_reaches_zero_exactly():
    """The implicit Euler step of the inclusion x' in -alpha Sgn(x) + d itself: x = 0 (to rounding, 1e-12 of
    the layer h alpha) after finitely many steps, and it stays there."""
    xs, us = _scalar_plant(_implicit, d_in_prediction=True)
    k = int(np.argmax(np.abs(xs) <= 1e-12 * H * ALPHA))
    assert 0 < k <= int(np.ceil(0.25 / (H * (ALPHA - D)))) + 2 and np.all(np.abs(xs[k:]) <= 1e-12 * H * ALPHA)
    np.testing.assert_allclose(us[k:], -D, rtol=1e-12)


def test_explicit_sign_chatters_with_amplitude_alpha_h():
    """u = -alpha sign(x_k): x keeps crossing 0 inside (-h (alpha - d), h (alpha + d)], a band of width up to
    2 alpha h (amplitude alpha h), and u switches between +-alpha instead of settling at -d."""
    xs, us = _scalar_plant(lambda x: -ALPHA * np.sign(x))
    tail_x, tail_u = xs[200:], us[200:]
    assert H * (ALPHA + D) <= np.ptp(tail_x) <= 2 * H * ALPHA * (1 + 1e-12)
    assert set(np.unique(tail_u)) == {-ALPHA, ALPHA}


def test_implicit_unit_scale_is_the_boundary_layer_with_epsilon_h_b_gain():
    """-gain s / max(||s||, h b gain): linear inside the layer, unit vector outside, continuous at its edge."""
    gain, hb = 30.0, 1e-3 * 0.4
    eps = hb * gain
    for ns in (0.1 * eps, 0.999 * eps, eps, 1.001 * eps, 10 * eps):
        expected = -gain / eps if ns <= eps else -gain / ns
        assert implicit_unit_scale(ns, gain, hb) == pytest.approx(expected, rel=1e-15)
    assert implicit_unit_scale(0.0, gain, hb) == pytest.approx(-1.0 / hb)  # u = -s / (h b) inside
    assert implicit_unit_scale(0.0, 0.0, hb) == 0.0


@pytest.mark.parametrize("objective", [True, False])
def test_implicit_tsm_law_is_3_23_with_epsilon_h_b_times_its_gain(objective, rng):
    """The TSM law with switching implicit equals (3.23) with epsilon = h b (c/a)(V + W + c'), inside and outside."""
    cfg = {"controller": {"objective": objective, "switching": "implicit"}, "simulation": {"control_period": 1e-3,
                                                                                           "dt": 1e-4}}
    m, bnd, tsm, q, qd, e, ed, integral, pdd, J_hat = _tsm_inputs(cfg, rng)
    assert tsm.hb == pytest.approx(1e-3 * nominal_input_gain(as_config(cfg)))
    for shrink in (1.0, 1e-3, 1e-6):  # outside and inside the layer
        v, w, s = _tsm_law(m, bnd, tsm, q, qd, e, shrink * ed, shrink * integral, pdd, J_hat)
        v_unit = _tsm_law(m, bnd, tsm._replace(implicit=False), q, qd, e, shrink * ed, shrink * integral, pdd,
                          J_hat)[0]
        gain_times_unit = v_unit * np.linalg.norm(s)  # -(gain) J_hat^T s
        eps = tsm.hb * np.linalg.norm(gain_times_unit) / np.linalg.norm(J_hat.T @ s)
        np.testing.assert_allclose(v, gain_times_unit / max(np.linalg.norm(s), eps), rtol=1e-12)
    assert np.linalg.norm(s) < eps  # the last case is inside the layer


def test_nominal_b_options():
    """b = a is the bound of (3.3); 'model' is lambda_max(J_hat M^-1 J_hat^T) at q(0); a number is itself."""
    base = {"controller": {"switching": "implicit"}}
    assert nominal_input_gain(as_config({"controller": {"switching": "implicit", "b_nominal": "a"}})) == 0.2
    assert nominal_input_gain(as_config({"controller": {"switching": "implicit", "b_nominal": 0.5}})) == 0.5
    b = nominal_input_gain(as_config(base))
    assert 0.3 < b < 0.45  # Section 4's arm at q(0): the eigenvalues of J_hat M^-1 J_hat^T reach about 0.37




def test_implicit_robust_term_of_the_baseline_is_delta_r_over_max_r_h_lambda_max_delta(rng):
    """(4.5) with robust_term implicit: v changes only in v_R, to Delta r / max(||r||, h Lambda_max Delta)."""
    cfg = as_config({"controller": {"kind": "zergeroglu", "robust_term": "implicit"},
                     "simulation": {"control_period": 1e-3, "dt": 1e-4}})
    run = compile_config(cfg)
    m, zp = run.model, run.ctl
    assert zp.implicit and zp.hb == pytest.approx(1e-3 * 6.0)
    pt = desired_motion(m.traj_kind, m.traj_params, 0.7)
    q = vec(Q0 + rng.normal(0, 0.2, 3))
    qd_ref = np.array(reference_motion(q, (0.0,) * 3, tail_sums(link_trig(q), zp.X_model), pt, zp, m.objective)[0])
    inside = 0
    for scale in (1.0, 1e-2, 1e-4):  # ||r|| around the layer h Lambda_max Delta = 0.06
        qd = vec(qd_ref - scale * rng.normal(0, 1, 3))  # qd_r does not depend on qd here: r = qd_r - qd
        v_i, r, _ = zergeroglu_controller(link_trig(q), q, qd, pt, m, zp)
        v_s, r_s, _ = zergeroglu_controller(link_trig(q), q, qd, pt, m, zp._replace(implicit=False))
        r, nr = np.array(r), np.linalg.norm(r)
        np.testing.assert_array_equal(r, r_s)
        d, eps_layer = zp.Delta, zp.hb * zp.Delta
        expected = (d / max(nr, eps_layer) - d * d / (nr * d + zp.eps_R)) * r
        np.testing.assert_allclose(np.array(v_i) - np.array(v_s), expected, rtol=1e-9, atol=1e-9)
        inside += nr < eps_layer
    assert 0 < inside < 3


def test_model_b_keeps_the_delayed_layer_from_oscillating():
    """b = lambda_max (d+1)^(d+1) / d^d: at g = lambda_max / b the dominant roots of the recursion
    s_(k+1) = s_k - g s_(k-d) merge into a repeated real one (critical damping); a slightly larger g makes
    them complex (an oscillating, i.e. overshooting, layer). Both still converge."""
    base = nominal_input_gain(as_config({"controller": {"switching": "implicit"}}))
    for d in (1, 2, 3):
        b = nominal_input_gain(as_config({"controller": {"switching": "implicit"}, "hardware": {"delay": d}}))
        g = base / b
        for gain, oscillates in ((g * 0.999, False), (g * 1.05, True)):
            roots = np.roots([1.0, -1.0] + [0.0] * (d - 1) + [gain])
            dominant = roots[np.abs(roots) >= np.abs(roots).max() - 1e-9]
            assert np.any(np.abs(dominant.imag) > 1e-6) == oscillates, (d, gain, roots)
            assert np.all(np.abs(roots) < 1)
