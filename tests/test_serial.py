"""The generic serial-chain core (model.chain, model.serial) against independent oracles.

- For the paper's planar 3R arm, the closed forms of model.dynamics (the regressor Y of Eqs (4.2),
  (4.4) from the physical parameters, Christoffel C) and model.kinematics (tail sums) give the same
  M, C qd, G, J, J-dot qd, dJ/dq, forward dynamics and RK4 step to 1e-12.
- For planar arms of 4..7 links and for random spatial chains (random placements, RX/RY/RZ and
  unaligned axes, full inertias), Pinocchio built by hand from the same parameters gives the same
  frames, M (CRBA), inverse dynamics (RNEA), G, C qd, forward dynamics (ABA), frame Jacobian and
  classical acceleration at 100 random states to 1e-10.
- Finite differences of the forward kinematics give J, of J give dJ/dq, of M give the Christoffel
  symbols, whose C times qd is the RNEA's C qd.
- Without friction and torque, RK4 conserves energy to its order: the drift shrinks ~h^4.
"""

from __future__ import annotations

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from pin_chains import chain_from_pinocchio, pin_spatial, random_inertia  # noqa: E402
from test_pinocchio import PARAM_SETS  # noqa: E402  (the paper's arm and three others, physical parameters)

from tsm_pipeline.model import dynamics, kinematics  # noqa: E402
from tsm_pipeline.model import serial as se  # noqa: E402
from tsm_pipeline.model.chain import (  # noqa: E402
    RX,
    RY,
    RZ,
    UNALIGNED,
    chain_data,
    friction_coefficients,
    planar_chain,
    serial_chain,
)

N_STATES = 100
PAPER_FRICTION = (2.0, 2.0, 5.0, 2.0, 0.2)  # d0..d4, config.schemas.Friction


def random_states(rng, n, count=N_STATES):
    """(q, qd, qdd): q over full turns, qd up to 4 rad/s, qdd up to 20 rad/s^2."""
    return [(rng.uniform(-np.pi, np.pi, n), rng.uniform(-4, 4, n), rng.uniform(-20, 20, n)) for _ in range(count)]


class MaxError:
    """The largest |ours - theirs| of a quantity over many states, relative to its largest |theirs|."""

    def __init__(self):
        self.err, self.scale = 0.0, 0.0

    def add(self, ours, theirs):
        self.err = max(self.err, float(np.abs(np.asarray(ours) - np.asarray(theirs)).max()))
        self.scale = max(self.scale, float(np.abs(theirs).max()))

    @property
    def relative(self) -> float:
        return self.err / self.scale


def _errors(names):
    return {name: MaxError() for name in names}


def _assert_within(errors, rtol):
    worst = {name: e.relative for name, e in errors.items()}
    assert max(worst.values()) < rtol, worst


# --- the paper's 3R arm: the closed forms ------------------------------------------------------

@pytest.mark.parametrize("name", list(PARAM_SETS))
def test_generic_3r_matches_the_closed_form(name, rng):
    """M, C qd, G (4.2)-(4.4), J, J-dot qd, dJ/dq (2.5) of the generic core = the 3R closed forms, to 1e-12."""
    masses, com, inertias, lengths, g = PARAM_SETS[name]
    chain = planar_chain(lengths, masses, com, inertias, g)
    Y = dynamics.regressor_from_physical(masses, com, inertias, lengths, g)
    data = chain_data(chain)
    X = np.array(lengths)
    errors = _errors(["M", "Cqd", "G", "p", "J", "Jdot_qd", "dJ"])
    for q, qd, _ in random_states(rng, 3):
        se.crba_into(chain, data, q)
        errors["M"].add(data.M, dynamics.mass_matrix(q, Y))
        se.rnea_into(chain, data, q, qd, np.zeros(3), 0.0)
        errors["Cqd"].add(data.tau, dynamics.coriolis_matrix(q, qd, Y) @ qd)
        se.rnea_into(chain, data, q, np.zeros(3), np.zeros(3), 1.0)
        errors["G"].add(data.tau, dynamics.gravity(q, Y))
        se.kinematics_into(chain, data, q, qd)
        dj = kinematics.jacobian_dq(q, X)
        errors["p"].add(data.ee_p[:2], kinematics.forward_kinematics(q, X))
        errors["J"].add(data.J[:2], kinematics.jacobian(q, X))
        errors["Jdot_qd"].add(data.a_ee[:2], (dj @ qd) @ qd)
        errors["dJ"].add(data.dJ[:2], dj)
        # the rest of the frame is that of a planar arm: no z motion, rotation about z only
        np.testing.assert_array_equal(data.J[2:5], 0.0)
        np.testing.assert_array_equal(data.J[5], 1.0)
        np.testing.assert_array_equal(data.a_ee[2:], 0.0)
        np.testing.assert_array_equal(data.dJ[2:], 0.0)
    _assert_within(errors, 1e-12)


@pytest.mark.parametrize("name", list(PARAM_SETS))
def test_generic_3r_plant_matches_the_closed_form(name, rng):
    """Forward dynamics (2.1) with friction (2.3) and one RK4 step = dynamics.forward_dynamics, rk4_step, to 1e-12."""
    masses, com, inertias, lengths, g = PARAM_SETS[name]
    chain = planar_chain(lengths, masses, com, inertias, g)
    Y = dynamics.regressor_from_physical(masses, com, inertias, lengths, g)
    data = chain_data(chain)
    d = friction_coefficients(PAPER_FRICTION, 3)
    errors = _errors(["qdd", "q", "qd"])
    for q, qd, tau in random_states(rng, 3):
        q_init = q + 0.1
        qdd = np.zeros(3)
        se.forward_dynamics_into(chain, data, q, qd, 10 * tau, d, q_init, qdd)
        errors["qdd"].add(qdd, dynamics.forward_dynamics(q, qd, 10 * tau, Y, PAPER_FRICTION, q_init))
        q1, qd1, q2, qd2 = q.copy(), qd.copy(), q.copy(), qd.copy()
        se.rk4_step_into(chain, data, q1, qd1, 10 * tau, d, q_init, 1e-3)
        dynamics.rk4_step_into(q2, qd2, 10 * tau, tuple(Y), PAPER_FRICTION, tuple(q_init), 1e-3)
        errors["q"].add(q1 - q, q2 - q)  # the step's increment, so the error is relative to the motion
        errors["qd"].add(qd1 - qd, qd2 - qd)
    _assert_within(errors, 1e-12)


def test_per_joint_friction_is_the_papers_friction_of_each_joints_constants(rng):
    """Joint i's D with constants d[:, i] is Eq. (2.3)'s D_i (dynamics.friction_terms) with those constants."""
    d = rng.uniform(0.5, 3.0, (5, 3))
    chain = planar_chain([0.4, 0.36, 0.3], [1.0] * 3, [0.2] * 3, [0.01] * 3)
    data, qdd = chain_data(chain), np.zeros(3)
    for q, qd, _ in random_states(rng, 3, count=20):
        qd[rng.integers(3)] = 0.0  # sign(0) = 0
        q_init = q - 0.2
        se.forward_dynamics_into(chain, data, q, qd, np.zeros(3), d, q_init, qdd)
        se.rnea_into(chain, data, q, qd, qdd, 1.0)  # M qdd + C qd + G = tau - D = -D
        for i in range(3):
            assert -data.tau[i] == pytest.approx(dynamics.friction(q, qd, q_init, d[:, i])[i], rel=1e-10, abs=1e-10)


# --- Pinocchio, built by hand --------------------------------------------------------------------

def pin_planar(lengths, masses, coms, inertias, g):
    """A planar n-R arm in Pinocchio: RZ joints, joint i+1 at (l_i, 0, 0), tip frame at (l_n, 0, 0), gravity -y."""
    model = pin.Model()
    parent, placement = 0, pin.SE3.Identity()
    for i in range(len(lengths)):
        jid = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint{i + 1}")
        model.appendBodyToJoint(jid, pin.Inertia(masses[i], np.array([coms[i], 0.0, 0.0]), inertias[i]),
                                pin.SE3.Identity())
        parent, placement = jid, pin.SE3(np.eye(3), np.array([lengths[i], 0.0, 0.0]))
    tip = model.addFrame(pin.Frame("tip", parent, placement, pin.FrameType.OP_FRAME))
    model.gravity.linear = np.array([0.0, -g, 0.0])
    return model, tip


def _pin_cases():
    rng = np.random.default_rng(2112)
    cases = {}
    for n in range(4, 8):
        lengths, masses = rng.uniform(0.15, 0.5, n), rng.uniform(0.5, 4.0, n)
        coms = lengths * rng.uniform(0.2, 0.8, n)
        inertias = [random_inertia(rng)[1] for _ in range(n)]
        g = 9.81
        cases[f"planar{n}"] = (planar_chain(lengths, masses, coms, np.array(inertias), g),
                               *pin_planar(lengths, masses, coms, inertias, g))
    for label, kinds in {"spatial7_unaligned": [UNALIGNED] * 7,
                         "spatial7_mixed": [RZ, RY, RX, UNALIGNED, RZ, RX, RY],
                         "spatial3_mixed": [RX, UNALIGNED, RY]}.items():
        model, tip = pin_spatial(rng, kinds)
        cases[label] = (chain_from_pinocchio(model, tip), model, tip)
    return cases


PIN_CASES = _pin_cases()


@pytest.mark.parametrize("case", list(PIN_CASES))
def test_the_core_matches_pinocchio(case):
    """Frames, M, RNEA, G, C qd, ABA, the frame Jacobian and J-dot qd agree with Pinocchio to 1e-10."""
    chain, model, tip = PIN_CASES[case]
    if case.startswith("spatial"):
        assert chain.axis_kind.tolist() == [{"JointModelRX": RX, "JointModelRY": RY, "JointModelRZ": RZ}.get(
            model.joints[i].shortname(), UNALIGNED) for i in range(1, model.njoints)]
    pdata, data, n = model.createData(), chain_data(chain), chain.n
    rng = np.random.default_rng(sum(map(ord, case)))
    errors = _errors(["R", "p", "ee_R", "ee_p", "M", "tau", "G", "Cqd", "qdd", "J", "Jdot_qd"])
    qdd = np.zeros(n)
    for q, qd, a in random_states(rng, n):
        pin.forwardKinematics(model, pdata, q, qd, np.zeros(n))
        pin.updateFramePlacements(model, pdata)
        se.kinematics_into(chain, data, q, qd)
        for i in range(n):
            errors["R"].add(data.R[i], pdata.oMi[i + 1].rotation)
            errors["p"].add(data.p[i], pdata.oMi[i + 1].translation)
        errors["ee_R"].add(data.ee_R, pdata.oMf[tip].rotation)
        errors["ee_p"].add(data.ee_p, pdata.oMf[tip].translation)
        acc = pin.getFrameClassicalAcceleration(model, pdata, tip, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        errors["Jdot_qd"].add(data.a_ee, np.concatenate([acc.linear, acc.angular]))
        errors["J"].add(data.J, pin.computeFrameJacobian(model, pdata, q, tip, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED))

        se.crba_into(chain, data, q)
        M = pin.crba(model, pdata, q)
        errors["M"].add(data.M, np.triu(M) + np.triu(M, 1).T)
        se.rnea_into(chain, data, q, qd, a, 1.0)
        errors["tau"].add(data.tau, pin.rnea(model, pdata, q, qd, a))
        G = pin.computeGeneralizedGravity(model, pdata, q).copy()
        se.rnea_into(chain, data, q, np.zeros(n), np.zeros(n), 1.0)
        errors["G"].add(data.tau, G)
        se.rnea_into(chain, data, q, qd, np.zeros(n), 0.0)
        errors["Cqd"].add(data.tau, pin.nonLinearEffects(model, pdata, q, qd) - G)
        tau = 10.0 * a
        se.forward_dynamics_into(chain, data, q, qd, tau, np.zeros((5, n)), q, qdd)
        errors["qdd"].add(qdd, pin.aba(model, pdata, q, qd, tau))
    _assert_within(errors, 1e-10)


def test_the_planar_short_path_is_the_3d_sweep(rng):
    """A chain of z joints with unrotated placements (``chain.planar``) takes the planar sweep of M and C qd + G and
    the planar kinematics; they give the 3-D sweep's terms of (2.1), frames, J and dJ/dq, also with placements,
    centres of mass and gravity off the plane and full inertia tensors (only their I_zz acts)."""
    n = 6
    placements = [(np.eye(3), rng.uniform(-0.3, 0.3, 3)) for _ in range(n)]
    bodies = []
    for _ in range(n):
        A = rng.normal(size=(3, 3))
        bodies.append((rng.uniform(0.5, 3.0), rng.uniform(-0.2, 0.2, 3), 0.01 * (A @ A.T + np.eye(3))))
    chain = serial_chain(placements, [(0.0, 0.0, 1.0)] * n, bodies, rng.normal(size=3) * 5.0)
    assert chain.planar
    spatial = chain._replace(planar=False)
    data, data3 = chain_data(chain), chain_data(spatial)
    d = friction_coefficients(PAPER_FRICTION, n)
    for q, qd, tau in random_states(rng, n, count=20):
        a, a3 = np.zeros(n), np.zeros(n)
        se.forward_dynamics_into(chain, data, q, qd, tau, d, q, a)
        se.forward_dynamics_into(spatial, data3, q, qd, tau, d, q, a3)
        np.testing.assert_allclose(data.M, data3.M, rtol=0, atol=1e-13 * np.abs(data3.M).max())
        np.testing.assert_allclose(data.tau, data3.tau, rtol=0, atol=1e-13 * np.abs(data3.tau).max())
        np.testing.assert_allclose(a, a3, rtol=0, atol=1e-11 * np.abs(a3).max())
    for q, qd, _ in random_states(rng, n, count=20):  # and its kinematics: frames, J, dJ/dq (the task's short path)
        se.kinematics_into(spatial, data3, q, qd)
        se.forward_kinematics(spatial, data3, q)
        se.planar_kinematics(chain, data, q, True)
        for name in ("p", "z", "ee_p", "ee_R", "J", "dJ"):
            ours, theirs = getattr(data, name), getattr(data3, name)
            np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-14 * max(1.0, np.abs(theirs).max()), err_msg=name)
    assert not serial_chain(placements, [(1.0, 0.0, 0.0)] + [(0.0, 0.0, 1.0)] * (n - 1), bodies).planar
    assert not serial_chain([(RZ_QUARTER, np.zeros(3))] + placements[1:], [(0.0, 0.0, 1.0)] * n, bodies).planar


RZ_QUARTER = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


# --- finite differences --------------------------------------------------------------------------

def _vee(S):
    return np.array([S[2, 1], S[0, 2], S[1, 0]])


@pytest.mark.parametrize("case", ["planar5", "spatial7_unaligned", "spatial7_mixed"])
def test_jacobian_and_its_derivatives_match_finite_differences(case):
    """J = d(p_e, R_e)/dq, dJ/dq = dJ/dq and J-dot qd = d(J qd)/dt along qd, by central differences."""
    chain = PIN_CASES[case][0]
    n, h = chain.n, 1e-6
    rng = np.random.default_rng(5)
    for q, qd, _ in random_states(rng, n, count=10):
        J, Jdot_qd, dJ = (x.copy() for x in se.jacobians(chain, q, qd))
        R_e = se.frames(chain, q)[2].copy()
        fd_J, fd_dJ = np.zeros((6, n)), np.zeros((6, n, n))
        for k in range(n):
            e = np.eye(n)[k] * h
            (_, _, Rp, pp), (_, _, Rm, pm) = se.frames(chain, q + e), se.frames(chain, q - e)
            fd_J[:3, k] = (pp - pm) / (2 * h)
            fd_J[3:, k] = _vee((Rp - Rm) / (2 * h) @ R_e.T)  # dR/dq_k R^T = [omega_k]x
            fd_dJ[:, :, k] = (se.jacobians(chain, q + e, qd)[0] - se.jacobians(chain, q - e, qd)[0]) / (2 * h)
        np.testing.assert_allclose(J, fd_J, atol=1e-8)
        np.testing.assert_allclose(dJ, fd_dJ, atol=1e-8)
        fd_Jdot = (se.jacobians(chain, q + h * qd, qd)[0] - se.jacobians(chain, q - h * qd, qd)[0]) / (2 * h)
        np.testing.assert_allclose(Jdot_qd, fd_Jdot @ qd, atol=1e-7)


@pytest.mark.parametrize("case", ["planar6", "spatial7_mixed"])
def test_mass_matrix_is_spd_and_the_christoffel_c_of_its_derivatives_is_the_rneas(case):
    """M is symmetric positive definite; the Christoffel C of finite differences of M gives the RNEA's C qd."""
    chain = PIN_CASES[case][0]
    n, h = chain.n, 1e-6
    rng = np.random.default_rng(6)
    for q, qd, _ in random_states(rng, n, count=10):
        M = se.mass_matrix(chain, q)
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0.0
        A, Li, b = M.copy(), np.zeros(n), qd.copy()
        se.cholesky(A, A, Li, n)  # in place
        np.testing.assert_allclose(np.tril(A), np.linalg.cholesky(M), rtol=1e-12, atol=1e-14 * np.abs(M).max())
        se.cholesky_solve(A, Li, b, n)
        np.testing.assert_allclose(M @ b, qd, rtol=1e-10, atol=1e-12 * np.abs(qd).max())
        dM = np.stack([(se.mass_matrix(chain, q + e) - se.mass_matrix(chain, q - e)) / (2 * h)
                       for e in np.eye(n) * h], axis=2)  # dM[i, j, k] = dM_ij/dq_k
        Gamma = 0.5 * (dM + dM.transpose(0, 2, 1) - dM.transpose(2, 0, 1))
        C = Gamma @ qd
        np.testing.assert_allclose(C @ qd, se.coriolis_times_qd(chain, q, qd), atol=1e-7 * np.abs(dM).max())
        S = dM @ qd - 2.0 * C  # dM/dt - 2C is skew for the Christoffel C
        np.testing.assert_allclose(S, -S.T, atol=1e-7 * np.abs(dM).max())


# --- energy --------------------------------------------------------------------------------------

def _energy_drift(chain, model, q0, qd0, h, T):
    pdata, data = model.createData(), chain_data(chain)
    n = chain.n
    q, qd, zero, d = q0.copy(), qd0.copy(), np.zeros(n), np.zeros((5, n))

    def energy():
        return pin.computeKineticEnergy(model, pdata, q, qd) + pin.computePotentialEnergy(model, pdata, q)

    E0, drift = energy(), 0.0
    for _ in range(round(T / h)):
        se.rk4_step_into(chain, data, q, qd, zero, d, q0, h)
        drift = max(drift, abs(energy() - E0))
    return drift / abs(E0)


@pytest.mark.parametrize("case", ["planar4", "spatial7_mixed"])
def test_rk4_conserves_energy_to_its_order(case):
    """No friction, no torque: the energy drift over 0.5 s shrinks ~16x when h halves (RK4 is 4th order).

    From rest-ish states the arms fall and whip (planar4's drift: 4.5e-4, 3.3e-5, 2.2e-6 of E).
    """
    chain, model, _ = PIN_CASES[case]
    rng = np.random.default_rng(7)
    q0, qd0 = rng.uniform(-np.pi, np.pi, chain.n), rng.uniform(-2, 2, chain.n)
    drifts = [_energy_drift(chain, model, q0, qd0, h, 0.5) for h in (2e-3, 1e-3, 5e-4)]
    assert drifts[-1] < 1e-5
    for coarse, fine in zip(drifts, drifts[1:], strict=False):
        assert 12.0 < coarse / fine < 20.0, drifts


# --- builders ------------------------------------------------------------------------------------

def test_builders_name_the_field_and_the_rule():
    ok = (np.eye(3), np.zeros(3))
    body = (1.0, np.zeros(3), np.eye(3) * 0.01)
    with pytest.raises(ValueError, match="joint 0 placement rotation must be a rotation matrix"):
        serial_chain([(2 * np.eye(3), np.zeros(3))], [(0, 0, 1)], [body])
    with pytest.raises(ValueError, match="joint 0 axis must be a nonzero vector"):
        serial_chain([ok], [(0, 0, 0)], [body])
    with pytest.raises(ValueError, match="link 0 mass must be >= 0"):
        serial_chain([ok], [(0, 0, 1)], [(-1.0, np.zeros(3), np.eye(3))])
    with pytest.raises(ValueError, match="one entry per joint"):
        serial_chain([ok, ok], [(0, 0, 1)], [body, body])
    with pytest.raises(ValueError, match=r"friction constants must have shape \(5,\) or \(5, 3\)"):
        friction_coefficients(np.zeros((3, 5)), 3)
    chain = serial_chain([ok], [(0, 0, 2.0)], [body])
    assert chain.axis_kind.tolist() == [RZ] and chain.axis[0].tolist() == [0.0, 0.0, 1.0]
