"""Faults that were planted one at a time into the code (issue 10) and survived the whole suite.

Each test below fails on its fault, against an oracle worked out by hand (analytic integrals, the
forward kinematics at q(0), the initial conditions the option selects), not by re-running the code.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tsm_pipeline import simulate
from tsm_pipeline.config.identity import run_id
from tsm_pipeline.sim import metrics as mx
from tsm_pipeline.sim.noise import noise_paths

T = np.round(np.arange(0, 10001) * 1e-3, 12)  # a 1 kHz recording grid over [0, 10] s


def cum_of(speed) -> np.ndarray:
    """Running integrals (int ||v|| dt, int ||v||^2 dt, 0) of the torque norm ||v(t)|| = speed(t), exactly."""
    out = np.zeros((T.size, 3))
    out[:, 0], out[:, 1] = speed(T, 1), speed(T, 2)
    return out


def test_torque_norm_readings_are_half_the_integral_and_half_the_root_of_the_square_integral():
    # ||v(t)|| = t: int_1^9 t dt = 40 and int_1^9 t^2 dt = (729 - 1) / 3
    l1, l2 = mx.torque_norms(T, cum_of(lambda t, p: t ** (p + 1) / (p + 1)), (1.0, 9.0))
    assert l1 == pytest.approx(0.5 * 40.0, rel=1e-12)
    assert l2 == pytest.approx(0.5 * math.sqrt(728.0 / 3.0), rel=1e-12)
    # a constant 3 N m over [1, 9] s: (1/2) 3 8 and (1/2) sqrt(9 8)
    l1, l2 = mx.torque_norms(T, cum_of(lambda t, p: 3.0 ** p * t), (1.0, 9.0))
    assert (l1, l2) == (pytest.approx(12.0), pytest.approx(0.5 * math.sqrt(72.0)))


@pytest.mark.parametrize("at", [5.0, 9.0])
def test_the_first_and_the_last_sample_of_a_window_count(at):
    e = np.zeros((T.size, 3))
    A = np.zeros(T.size)
    k = int(np.flatnonzero(T == at)[0])
    e[k] = (0.0, -0.25, 0.5)
    A[k] = 4001.0  # the window [5, 9] s holds 4001 samples at 1 kHz
    outside = int(np.flatnonzero(T == 9.001)[0])
    e[outside] = (7.0, 7.0, 7.0)  # just past the window: must not count
    assert mx.max_abs_errors(T, e, (5.0, 9.0)) == (0.25, 0.5)
    assert mx.mean_objective(T, A, (5.0, 9.0)) == pytest.approx(1.0)


def test_settling_time_is_the_first_sample_after_the_last_one_above_the_threshold():
    e = np.zeros((T.size, 3))
    e[: int(np.flatnonzero(T == 2.0)[0]) + 1, 0] = 1e-3  # ||e^e|| = threshold up to t = 2 s inclusive
    e[100, 1] = 0.5
    assert mx.settling_time(T, e, 1e-3) == 2.001
    assert mx.settling_time(T, np.zeros((T.size, 3)), 1e-3) == 0.0  # settled from the start
    e[-1, 0] = 1.0
    assert math.isnan(mx.settling_time(T, e, 1e-3))  # above at the end: never settles


SHORT = {"simulation": {"t_final": 0.01}, "evaluation": {"torque_window": [0, 0.01], "error_window": [0, 0.01]}}


def test_differentiator_zero_init_starts_the_rate_estimates_at_zero():
    """s = e-dot_hat + integral with the integral 0 at t = 0; exact init: e-dot(0) = J qd(0) - pd'(0) = (0, -0.15, 0)
    on the circle (qd(0) = 0, pd'(0) = radius omega (-sin 0, cos 0)); zero init: 0."""
    def s0(init):
        return simulate({**SHORT, "controller": {"kind": "tsm", "velocities": "differentiator",
                                                 "differentiator": {"init": init}}}).s[0]

    np.testing.assert_allclose(s0("exact"), [0.0, -0.15, 0.0], atol=1e-12)
    np.testing.assert_array_equal(s0("zero"), [0.0, 0.0, 0.0])
    # the baseline's filtered error r = qd_r - qd_hat: starting qd_hat at 0 instead of qd(0) adds qd(0)
    qd0 = [0.3, -0.2, 0.1]

    def r0(init):
        return simulate({**SHORT, "robot": {"qd0": qd0}, "controller": {
            "kind": "zergeroglu", "velocities": "differentiator", "differentiator": {"init": init}}}).s[0]

    np.testing.assert_allclose(r0("zero") - r0("exact"), qd0, atol=1e-9)


def test_the_baseline_with_estimated_kinematics_computes_its_error_with_x_hat():
    """At q(0) = (-pi/2, pi/2, 0) the end effector is at (X2 + X3, -X1); p_d(0) = (0.55, 0.4)."""
    def ee0(kinematics):
        return simulate({**SHORT, "controller": {"kind": "zergeroglu", "kinematics": kinematics}}).e_hat[0]

    np.testing.assert_allclose(ee0("exact"), [0.36 + 0.3 - 0.55, -0.4 - 0.4], atol=1e-12)
    np.testing.assert_allclose(ee0("estimated"), [0.28 + 0.35 - 0.55, -0.5 - 0.4], atol=1e-12)


@pytest.mark.parametrize("kind", ["white", "wiener", "literal"])
def test_every_noise_channel_has_its_own_random_stream(kind):
    n, h, level = 20000, 1e-5, 1e-3
    eta_q, eta_e = noise_paths(kind, level, n, h, (3, 3), seed=7)
    if kind == "white":
        xi_q, xi_e = eta_q / level, eta_e / level
    else:  # increments level sqrt(t_k) step xi_k, step sqrt(h) (Wiener) or h (as printed)
        step = math.sqrt(h) if kind == "wiener" else h
        scale = level * np.sqrt(np.arange(1, n)[:, None] * h) * step
        xi_q, xi_e = np.diff(eta_q, axis=0)[1:] / scale, np.diff(eta_e, axis=0)[1:] / scale
    xi = np.hstack([xi_q, xi_e])
    corr = np.corrcoef(xi, rowvar=False)
    off = corr[~np.eye(6, dtype=bool)]
    assert np.abs(off).max() < 5 / math.sqrt(len(xi)), corr  # six independent standard normals
    np.testing.assert_allclose(xi.std(axis=0), 1.0, rtol=0.05)
    assert noise_paths(kind, level, 10, h, (3, 3), seed=8)[0].tolist() != noise_paths(kind, level, 10, h, (3, 3),
                                                                                      seed=7)[0].tolist()


def test_runs_that_differ_only_in_the_noise_level_have_different_ids():
    ids = {run_id({"uncertainty": {"noise": {"kind": kind, key: level}}})
           for kind, key in (("white", "std"), ("wiener", "scale"), ("literal", "scale")) for level in (1e-3, 2e-3)}
    assert len(ids) == 6


# --- survivors of the mutation run (make mutate) that were real gaps ------------------------------


def test_chattering_index_is_the_total_variation_per_second_over_the_window():
    cum = np.zeros((T.size, 3))
    cum[:, 2] = 7.0 * T + 100.0  # total variation grows 7 N m per second, from an offset
    assert mx.chattering_index(T, cum, (5.0, 9.0)) == pytest.approx(7.0, rel=1e-12)
    cum[:, 2] = np.where(T < 5.0, 0.0, (T - 5.0) ** 2)  # 16 N m between 5 and 9 s
    assert mx.chattering_index(T, cum, (5.0, 9.0)) == pytest.approx(4.0, rel=1e-12)
    assert math.isnan(mx.chattering_index(T[T < 8.0], cum[T < 8.0], (5.0, 9.0)))  # window not covered


def test_peak_torque_is_the_largest_sample_and_undefined_without_samples():
    assert mx.peak_torque(np.array([1.0, 5.5, 2.0])) == 5.5
    assert math.isnan(mx.peak_torque(np.array([])))


def test_a_metric_is_undefined_unless_the_samples_cover_its_window():
    cum = cum_of(lambda t, p: t)
    e = np.ones((T.size, 3))
    late, early = T >= 1.001, T <= 8.999  # start just after the window, or end just before it
    for keep in (late, early):
        assert all(math.isnan(x) for x in mx.torque_norms(T[keep], cum[keep], (1.0, 9.0)))
        assert all(math.isnan(x) for x in mx.max_abs_errors(T[keep], e[keep], (1.0, 9.0)))
        assert math.isnan(mx.mean_objective(T[keep], e[keep, 0], (1.0, 9.0)))
    exact = (T >= 1.0) & (T <= 9.0)  # exactly the window: covered
    assert mx.torque_norms(T[exact], cum[exact], (1.0, 9.0))[0] == pytest.approx(4.0)
    assert all(math.isnan(x) for x in mx.torque_norms(np.array([]), np.zeros((0, 3)), (1.0, 9.0)))


def test_a_small_l2_torque_norm_is_not_rounded_up():
    # int ||v||^2 dt = 0.01 over the window: (1/2) sqrt(0.01) = 0.05
    _, l2 = mx.torque_norms(T, cum_of(lambda t, p: 0.1 ** p * t), (1.0, 2.0))
    assert l2 == pytest.approx(0.05, rel=1e-9)
