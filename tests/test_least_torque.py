"""The least-torque perfect tracker (issue 20): the arm adapter, the optimiser where the answer is known, and the
stored floors of the paper's setting against independent computations.

Oracles: model.dynamics' scalar inverse dynamics and Pinocchio's recursive Newton-Euler (the adapter); a planar
2R written here, whose only exact tracker is its closed-form inverse kinematics (the optimiser); the motion that
holds the last link level, phi = q1 + q2 + q3 = 0, whose torque the issue computed independently (134.3 / 367.0);
and the A-optimal perfect tracker, an exact tracker the floors must not exceed.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tsm_pipeline.model import dynamics as dyn
from tsm_pipeline.model import kinematics as kin
from tsm_pipeline.report.floors import stored_study
from tsm_pipeline.sim import least_torque as lt
from tsm_pipeline.sim import torque_floors as tf
from tsm_pipeline.sim.arm import PaperArm
from tsm_pipeline.sim.floor import floor_metrics

PAPER = {}  # RunConfig() is the paper's Section 4 setting
STUDY = stored_study()  # (numbers, coefficients) of benchmarks/least_torque_floors.py, or None


def norms(t: np.ndarray, tau: np.ndarray) -> tuple[float, float]:
    """(integral, L2) readings by the trapezoid, written out: (1/2) int ||tau|| dt, (1/2) sqrt(int ||tau||^2 dt)."""
    nv = np.linalg.norm(tau, axis=1)
    trap = lambda f: float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(t)))  # noqa: E731
    return 0.5 * trap(nv), 0.5 * math.sqrt(trap(nv**2))


# --- the adapter ------------------------------------------------------------------------------------


def test_the_paper_arm_evaluates_the_model_on_arrays():
    arm = PaperArm.from_config(PAPER)
    rng = np.random.default_rng(7)
    q, qd, qdd = rng.normal(size=(3, 40, 3)) * (1.5, 2.0, 3.0)
    qd[::5, 1] = 0.0  # sign(0) = 0
    v = arm.torque(q, qd, qdd)
    for i in range(40):
        np.testing.assert_allclose(v[i], dyn.inverse_dynamics(q[i], qd[i], qdd[i], arm.Y, arm.d, arm.q_init),
                                   rtol=1e-12, atol=1e-10)
        np.testing.assert_allclose(arm.forward(q[i:i + 1])[0], kin.forward_kinematics(q[i], arm.X), atol=1e-14)
        np.testing.assert_allclose(arm.jacobian(q[i:i + 1])[0], kin.jacobian(q[i], arm.X), atol=1e-14)


def test_the_paper_arm_rigid_body_torque_is_pinocchios():
    pin = pytest.importorskip("pinocchio")
    from test_pinocchio import PARAM_SETS, build_pinocchio_arm

    masses, com, inertias, lengths, g = PARAM_SETS["light_tip_offset_com"]
    arm = PaperArm(np.array(lengths), dyn.regressor_from_physical(masses, com, inertias, lengths, g), np.zeros(5),
                   np.zeros(3))
    model, _ = build_pinocchio_arm(masses, com, inertias, lengths, g)
    data = model.createData()
    rng = np.random.default_rng(3)
    q, qd, qdd = rng.normal(size=(3, 20, 3))
    v = arm.torque(q, qd, qdd)
    for i in range(20):
        np.testing.assert_allclose(v[i], pin.rnea(model, data, q[i], qd[i], qdd[i]), rtol=1e-9, atol=1e-9)


def test_the_smoothed_friction_tends_to_the_exact_one_away_from_zero_speed():
    arm = PaperArm.from_config(PAPER)
    rng = np.random.default_rng(1)
    q, qd = rng.normal(size=(2, 200, 3))
    qd = np.where(np.abs(qd) < 1e-3, 1e-3, qd)
    np.testing.assert_allclose(arm.friction(q, qd, 1e-5), arm.friction(q, qd, 0.0), atol=1e-12)
    assert not np.allclose(arm.friction(q, qd, 1.0), arm.friction(q, qd, 0.0), atol=1e-3)


# --- a non-redundant arm: the unique exact tracker -----------------------------------------------------


class TwoLink:
    """A planar 2R in a vertical plane (n = m = 2), its dynamics in closed form, viscous friction only."""

    n, m = 2, 2
    l1, l2 = 0.5, 0.4
    a, b, d, g1, g2, visc = 1.8, 0.35, 0.3, 40.0, 12.0, 0.7

    def forward(self, q):
        c1, s1, c12, s12 = np.cos(q[:, 0]), np.sin(q[:, 0]), np.cos(q.sum(1)), np.sin(q.sum(1))
        return np.column_stack([self.l1 * c1 + self.l2 * c12, self.l1 * s1 + self.l2 * s12])

    def jacobian(self, q):
        s1, c1, s12, c12 = np.sin(q[:, 0]), np.cos(q[:, 0]), np.sin(q.sum(1)), np.cos(q.sum(1))
        return np.stack([np.column_stack([-self.l1 * s1 - self.l2 * s12, -self.l2 * s12]),
                         np.column_stack([self.l1 * c1 + self.l2 * c12, self.l2 * c12])], axis=1)

    def torque(self, q, qd, qdd, smooth=0.0):
        c2, s2 = np.cos(q[:, 1]), np.sin(q[:, 1])
        m11, m12, m22 = self.a + 2 * self.b * c2, self.d + self.b * c2, self.d
        h1 = -self.b * s2 * (2 * qd[:, 0] * qd[:, 1] + qd[:, 1] ** 2)
        h2 = self.b * s2 * qd[:, 0] ** 2
        g = (self.g1 * np.cos(q[:, 0]) + self.g2 * np.cos(q.sum(1)), self.g2 * np.cos(q.sum(1)))
        return np.column_stack([m11 * qdd[:, 0] + m12 * qdd[:, 1] + h1 + g[0],
                                m12 * qdd[:, 0] + m22 * qdd[:, 1] + h2 + g[1]]) + self.visc * qd

    def path(self, t):
        """A circle inside the workspace, with its two time derivatives."""
        w = 1.3
        p = np.column_stack([0.45 + 0.12 * np.cos(w * t), 0.3 + 0.12 * np.sin(w * t)])
        pd = np.column_stack([-0.12 * w * np.sin(w * t), 0.12 * w * np.cos(w * t)])
        return p, pd, -w * w * (p - [0.45, 0.3])

    def inverse(self, t):
        """The elbow-up inverse kinematics and its rates, in closed form (q, J^-1 pd, J^-1 (pdd - Jdot qd))."""
        p, pd, pdd = self.path(t)
        c2 = (np.einsum("ki,ki->k", p, p) - self.l1**2 - self.l2**2) / (2 * self.l1 * self.l2)
        q2 = np.arccos(c2)
        q1 = np.arctan2(p[:, 1], p[:, 0]) - np.arctan2(self.l2 * np.sin(q2), self.l1 + self.l2 * np.cos(q2))
        q = np.column_stack([q1, q2])
        J = self.jacobian(q)
        qd = np.linalg.solve(J, pd[:, :, None])[:, :, 0]
        h = 1e-6
        Jdot = (self.jacobian(q + h * qd) - self.jacobian(q - h * qd)) / (2 * h)
        qdd = np.linalg.solve(J, (pdd - np.einsum("kij,kj->ki", Jdot, qd))[:, :, None])[:, :, 0]
        return q, qd, qdd


def test_a_non_redundant_arm_gets_the_torque_of_its_unique_exact_tracker():
    arm, window = TwoLink(), (0.0, 2.0)
    t = np.linspace(*window, 4001)
    exact = norms(t, arm.torque(*arm.inverse(t)))
    start = lt.fit_motion(t, arm.inverse(t)[0] + 0.01, window, 8, 5)  # a little off the path
    for reading, value in zip(("integral", "l2"), exact, strict=True):
        tr = lt.refine(arm, lambda s: arm.path(np.asarray(s))[0], start, lt.Constraints("none"), reading, (8, 16))[-1]
        assert tr.value == pytest.approx(value, rel=2e-5)
        assert tr.task_error < 1e-6


# --- the paper's arm ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def phi_zero():
    """The motion holding phi = q1 + q2 + q3 = 0 on q(0)'s elbow branch over [1, 9] s: q from the 2R inverse
    kinematics of the wrist, qd and qdd by central differences in time, torque by model.dynamics."""
    arm = PaperArm.from_config(PAPER)
    t = np.linspace(1.0, 9.0, 8001)
    h = 1e-4
    qs = [arm.fixed_last_link(tf.paper_target(PAPER)(t + s), 0.0, 1.0) for s in (-h, 0.0, h)]
    qd, qdd = (qs[2] - qs[0]) / (2 * h), (qs[2] - 2 * qs[1] + qs[0]) / h**2
    tau = np.array([dyn.inverse_dynamics(qs[1][i], qd[i], qdd[i], arm.Y, arm.d, arm.q_init) for i in range(t.size)])
    return t, qs[1], qd, tau


def test_holding_the_last_link_level_needs_the_issues_torque(phi_zero):
    t, q, _, tau = phi_zero
    integral, l2 = norms(t, tau)
    assert l2 == pytest.approx(134.3, abs=0.05) and integral == pytest.approx(367.0, abs=0.05)
    assert np.abs(q.sum(axis=1)).max() < 1e-12


def test_the_optimiser_beats_both_exact_trackers_on_a_short_window():
    """Over [1, 2.5] s on q(0)'s branch: the optimum tracks between its collocation points, its torque is the
    model's, and it needs less than the A-optimal and the phi = 0 trackers on the same window."""
    cfg = {"evaluation": {"torque_window": [1.0, 2.5]}}
    arm, target, cons = PaperArm.from_config(cfg), tf.paper_target(cfg), tf.constraints(cfg, "elbow")
    window = (1.0, 2.5)
    start = tf.starts(cfg, window)["A-optimal"]
    t = np.linspace(*window, start.shape[0])
    tr = lt.refine(arm, target, lt.fit_motion(t, start, window, 6, 5), cons, "l2", (6, 12, 24))[-1]
    fine = np.linspace(*window, 15001)  # 0.1 ms: 625 points per collocation interval
    q, qd, qdd = (tr.motion(fine, nu) for nu in range(3))
    assert np.abs(arm.forward(q) - target(fine)).max() < 5e-4  # 24 intervals; the 16+ of the study reach 1e-5
    assert cons.holds(q, qd, slack=1e-9)
    for i in np.linspace(0, fine.size - 1, 25).astype(int):
        np.testing.assert_allclose(arm.torque(q[i:i + 1], qd[i:i + 1], qdd[i:i + 1])[0],
                                   dyn.inverse_dynamics(q[i], qd[i], qdd[i], arm.Y, arm.d, arm.q_init), atol=1e-9)
    a_opt = floor_metrics(cfg, window)["floor_torque_norm_l2"]
    phi0 = arm.fixed_last_link(target(fine), 0.0, 1.0)
    phi0_l2 = norms(fine, arm.torque(phi0, np.gradient(phi0, fine, axis=0),
                                     np.gradient(np.gradient(phi0, fine, axis=0), fine, axis=0)))[1]
    assert tr.l2 < min(a_opt, phi0_l2)


def test_a_start_outside_the_speed_limit_is_refused_with_the_reason():
    cfg = PAPER
    window = (1.0, 9.0)
    arm, target = PaperArm.from_config(cfg), tf.paper_target(cfg)
    t = np.linspace(*window, 801)
    fast = lt.fit_motion(t, tf.starts(cfg, window)["A-optimal"] + 0.3 * np.sin(20 * t)[:, None], window, 16, 5)
    with pytest.raises(ValueError, match="joint speeds exceed qd_max"):
        lt.least_torque(arm, target, fast, tf.constraints(cfg, "speed"))


# --- the stored floors of the paper's setting ----------------------------------------------------------


needs_study = pytest.mark.skipif(STUDY is None, reason="no stored study (benchmarks/least_torque_floors.py)")


@pytest.fixture(scope="module")
def stored():
    return {(r["set"], r["reading"]): r for r in STUDY[0]["floors"]}


@needs_study
def test_the_stored_study_is_of_the_paper_setting_and_complete(stored):
    assert STUDY[0]["key"] == tf.floors_key(PAPER)
    assert set(stored) == {(k, r) for k in tf.SET_KEYS for r in lt.READINGS}


@needs_study
@pytest.mark.parametrize("key", tf.SET_KEYS)
def test_each_stored_floor_is_an_exact_tracker_inside_its_set(stored, key, phi_zero):
    arm, target = PaperArm.from_config(PAPER), tf.paper_target(PAPER)
    cons = tf.constraints(PAPER, key)
    a_opt = floor_metrics(PAPER)
    t_phi, q_phi, qd_phi, tau_phi = phi_zero
    phi_in_set = cons.holds(q_phi, qd_phi)
    for reading in lt.READINGS:
        rec = stored[(key, reading)]
        motion = tf.motion_of(rec, STUDY[1][tf.record_name(rec)])
        fine = np.linspace(*motion.window, 40001)  # 0.2 ms, about 80 points per collocation interval
        q, qd, qdd = (motion(fine, nu) for nu in range(3))
        assert np.abs(arm.forward(q) - target(fine)).max() < 1e-5  # tracks between the collocation points
        assert cons.holds(q, qd, slack=1e-9)
        tau = np.array([dyn.inverse_dynamics(q[i], qd[i], qdd[i], arm.Y, arm.d, arm.q_init)
                        for i in range(0, fine.size, 5)])  # the model's own scalar inverse dynamics
        integral, l2 = norms(fine[::5], tau)
        value = {"integral": integral, "l2": l2}[reading]
        assert value == pytest.approx(rec["levels"][-1][reading], rel=2e-4)  # the stored number, re-evaluated
        assert value < a_opt[f"floor_torque_norm_{reading}"]
        if phi_in_set:
            assert value < {"integral": 367.0, "l2": 134.3}[reading]


@needs_study
def test_the_stored_floors_rise_with_the_constraints_and_have_converged(stored):
    for reading in lt.READINGS:
        values = [stored[(k, reading)]["levels"][-1][reading] for k in tf.SET_KEYS]
        assert all(a <= b * (1 + 1e-3) for a, b in zip(values, values[1:], strict=False)), values
        for k in tf.SET_KEYS:
            last, before = (lev[reading] for lev in stored[(k, reading)]["levels"][-1:-3:-1])
            assert abs(last - before) <= 1e-3 * before, (k, reading, last, before)


@needs_study
@pytest.mark.slow
def test_the_search_reproduces_the_stored_study_on_its_coarse_levels(stored):
    """floors() on 16 and 32 intervals for set (d), L2: the same start and the same numbers as the stored study."""
    (fl,) = tf.floors(PAPER, (16, 32), keys=("speed",), readings=("l2",))
    rec = stored[("speed", "l2")]
    assert fl.start == rec["start"]
    for tr, lev in zip(fl.levels, rec["levels"][:2], strict=True):
        assert tr.l2 == pytest.approx(lev["l2"], rel=1e-9) and tr.integral == pytest.approx(lev["integral"], rel=1e-9)
