"""The spatial pose task's orientation error e_o = 2 eps, eps the vector part of the quaternion of R R_d^T
(model.orientation, model.extended.task_error; docs/interpretation.md, "Pose tasks: the orientation error").

- The quaternion of Rot(k, theta) is (cos(theta/2), sin(theta/2) k) (Rodrigues' rotation, built independently),
  over every branch of Shepperd's method; so e_o = 2 sin(theta/2) k: zero exactly when R = R_d, nonzero for
  0 < theta <= pi.
- Where it is singular: E = eta I - S(eps) has singular values 1, 1, eta, so it loses rank at theta = pi, where e_o
  jumps from 2k to -2k (eta >= 0 picks the hemisphere).
- Along a trajectory of a random spatial 7R chain (q(t) quadratic) against a turning desired orientation (the 3-D
  circle's R_d(t) = Rot(n, omega t) R_0): central differences of e give e-dot (every row: positions, orientation,
  e^a), and of e-dot give J qdd + J-dot qd - pdd on the task rows: the sensor's pdd is the part of e-ddot that
  neither qdd nor J-dot qd makes.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from pin_chains import chain_from_pinocchio, pin_spatial  # noqa: E402

from tsm_pipeline.model import serial as se  # noqa: E402
from tsm_pipeline.model.chain import RX, RY, RZ, UNALIGNED, chain_data  # noqa: E402
from tsm_pipeline.model.extended import SPATIAL_POSE, task_data, task_error_into, task_objective  # noqa: E402
from tsm_pipeline.model.orientation import error_map, error_quaternion  # noqa: E402
from tsm_pipeline.model.trajectories import CIRCLE_3D, N_PARAMS, desired_task, plane_basis  # noqa: E402


def rotation(k, theta):
    k = np.asarray(k, float) / np.linalg.norm(k)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(theta) * K + (1.0 - np.cos(theta)) * K @ K


def random_rotation(rng):
    return rotation(rng.normal(size=3), rng.uniform(0.0, np.pi))


def error(R, R_d):
    """(e_o, eta) of R against R_d."""
    _, eta, eps = error_quaternion(tuple(R.reshape(9)), tuple(R_d.reshape(9)))
    return 2.0 * np.array(eps), eta


def test_the_error_is_twice_the_quaternions_vector_part_on_every_branch(rng):
    """e_o of R = Rot(k, theta) R_d is 2 sin(theta/2) k, eta = cos(theta/2), for axes near x, y, z and any theta."""
    worst = 0.0
    for axis in (None, (1.0, 0.05, -0.02), (0.03, 1.0, 0.1), (-0.1, 0.02, 1.0)):  # near pi: each largest diagonal
        for theta in np.concatenate([rng.uniform(0.0, np.pi, 30), np.pi - rng.uniform(0.0, 1e-3, 10)]):
            k = rng.normal(size=3) if axis is None else np.asarray(axis)
            k = k / np.linalg.norm(k)
            R_d = random_rotation(rng)
            e, eta = error(rotation(k, theta) @ R_d, R_d)
            worst = max(worst, np.abs(e - 2 * np.sin(theta / 2) * k).max(), abs(eta - np.cos(theta / 2)))
    assert worst < 1e-12


def test_the_error_is_zero_exactly_when_the_orientation_matches(rng):
    for _ in range(100):
        R_d = random_rotation(rng)
        np.testing.assert_allclose(error(R_d, R_d)[0], 0.0, atol=1e-15)
        theta = rng.uniform(1e-6, np.pi)
        e, _ = error(rotation(rng.normal(size=3), theta) @ R_d, R_d)
        assert np.linalg.norm(e) == pytest.approx(2 * np.sin(theta / 2), rel=1e-9)
        assert np.linalg.norm(e) > 0.0


def test_its_rate_map_is_singular_at_a_half_turn_where_the_error_jumps():
    """E = eta I - S(eps): singular values 1, 1, eta = cos(theta/2), 0 at theta = pi; e_o flips sign across pi."""
    k = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    for theta in (0.3, 2.0, np.pi - 1e-3, np.pi):
        e, eta = error(rotation(k, theta), np.eye(3))
        E = np.column_stack([error_map(eta, tuple(e / 2), tuple(c)) for c in np.eye(3)])
        np.testing.assert_allclose(np.sort(np.linalg.svd(E)[1]), [abs(np.cos(theta / 2)), 1.0, 1.0], atol=1e-12)
    before, after = error(rotation(k, np.pi - 1e-6), np.eye(3))[0], error(rotation(k, np.pi + 1e-6), np.eye(3))[0]
    np.testing.assert_allclose(before, 2 * k, atol=1e-6)
    np.testing.assert_allclose(after, -2 * k, atol=1e-6)


@pytest.fixture(scope="module")
def chain():
    return chain_from_pinocchio(*pin_spatial(np.random.default_rng(11), [RZ, RY, RX, UNALIGNED, RZ, RX, RY]))


def circle_params(chain, q0):
    u, v = plane_basis((0.0, 0.6, 0.8))
    params = np.zeros(N_PARAMS)
    params[0:3], params[3:6], params[6:9] = (0.2, 0.1, 0.3), u, v
    params[9:12] = 0.15, 0.5, 0.4
    params[12:21] = se.frames(chain, q0)[2].reshape(9)
    params[21] = 1.0  # turning: omega_d = omega n
    return tuple(params)


def test_the_error_and_its_rate_along_a_trajectory_match_finite_differences(chain):
    """e-dot = de/dt and e-ddot = J qdd + J-dot qd - pdd along q(t) = q0 + qd0 t + a t^2/2 against R_d(t), every row."""
    n = chain.n
    rng = np.random.default_rng(3)
    q0, qd0, a = rng.uniform(-2, 2, n), rng.uniform(-0.5, 0.5, n), rng.uniform(-1, 1, n)
    params = circle_params(chain, q0 + 0.2)  # the error starts away from zero (theta ~ 1 rad)
    obj = task_objective(rng.uniform(-1, 1, n), 0.05, True, SPATIAL_POSE)
    data, task = chain_data(chain), task_data(n, 6)

    def sense(t):
        q, qd = q0 + qd0 * t + 0.5 * a * t * t, qd0 + a * t
        e, ed, pdd = np.zeros(n), np.zeros(n), np.zeros(n)
        task_error_into(chain, data, task, obj, q, qd, desired_task(CIRCLE_3D, params, t), e, ed, pdd)
        return e, ed, pdd, task.J.copy(), q, qd

    h = 1e-5
    for t in (0.0, 0.6, 1.3):
        e, ed, pdd, J, q, qd = sense(t)
        assert 0.1 < np.linalg.norm(e[3:6]) < 1.9  # well inside the domain theta < pi
        ep, edp, *_ = sense(t + h)
        em, edm, *_ = sense(t - h)
        np.testing.assert_allclose(ed, (ep - em) / (2 * h), rtol=0, atol=1e-8 * np.abs(ed).max())
        Jdot_qd = se.jacobians(chain, q, qd)[1].copy()  # the frame's classical acceleration at qdd = 0
        eta = np.sqrt(max(0.0, 1.0 - e[3:6] @ e[3:6] / 4))
        Jdot_qd[3:6] = error_map(eta, tuple(e[3:6] / 2), tuple(Jdot_qd[3:6]))  # d(E J_omega)/dt's J-dot part: E J-dot
        rows = slice(0, 6)
        np.testing.assert_allclose((J @ a)[rows] + Jdot_qd - pdd[rows], ((edp - edm) / (2 * h))[rows], rtol=0,
                                   atol=1e-7 * np.abs(pdd[rows]).max())
