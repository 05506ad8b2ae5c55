"""Desired motions of every kind (model.trajectories.desired_task) against finite differences and their geometry.

- Position, velocity, acceleration, the desired rotation R_d (dR_d/dt R_d^T = S(omega_d)), omega_d and omega_d', and
  the planar pose's phi_d, phi_d', phi_d'': each the central difference of the one before, for the planar circle
  (turning and not), set point and lemniscate, the 3-D circle (turning and not) and the figure-8.
- The planar kinds' position is the paper arm's ``desired_motion`` (z = 0); the 3-D circle lies in its plane at its
  radius, and with a normal along z it is the planar circle; the figure-8 is 2a wide and 2b high, passes its centre
  twice and repeats after 2 pi/omega; turning, R_d makes one full turn about the normal per period.
"""

from __future__ import annotations

import numpy as np
import pytest

from tsm_pipeline.model.trajectories import (
    CIRCLE,
    CIRCLE_3D,
    FIGURE8,
    LEMNISCATE,
    SETPOINT,
    desired_motion,
    desired_pose,
    plane_basis,
)


def rotation(k, theta):
    k = np.asarray(k, float) / np.linalg.norm(k)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(theta) * K + (1.0 - np.cos(theta)) * K @ K


def spatial(kind, normal, numbers, R0, turning=0.0):
    u, v = plane_basis(normal)
    return np.concatenate([[0.3, -0.1, 0.5], u, v, numbers, R0.reshape(9), [turning]])


R0 = rotation((0.2, -0.4, 1.0), 0.9)
NORMAL = np.array([0.0, 0.6, 0.8])
KINDS = {
    "circle": (CIRCLE, [0.4, 0.4, 0.15, 1.0, 0.3, 0.2, 0.0]),
    "circle_turning": (CIRCLE, [0.4, 0.4, 0.15, 1.3, 0.3, 0.2, 1.0]),
    "setpoint": (SETPOINT, [0.5, 0.3, 0.0, 0.0, 0.0, -0.4]),
    "lemniscate": (LEMNISCATE, [0.4, 0.4, 0.15, 1.2, 0.0, 0.1]),
    "circle3d": (CIRCLE_3D, spatial(CIRCLE_3D, NORMAL, [0.15, 1.0, 0.2], R0)),
    "circle3d_turning": (CIRCLE_3D, spatial(CIRCLE_3D, NORMAL, [0.15, 1.4, 0.2], R0, 1.0)),
    "figure8": (FIGURE8, spatial(FIGURE8, (1.0, 0.0, 0.0), [0.1, 0.05, np.pi], R0)),
}


def _vee(S):
    return np.array([S[2, 1], S[0, 2], S[1, 0]])


@pytest.mark.parametrize("name", list(KINDS))
def test_each_derivative_is_the_central_difference_of_the_one_before(name):
    kind, params = KINDS[name]
    h = 1e-6
    for t in (0.0, 0.37, 2.9, 7.1):
        d, dp, dm = (desired_pose(kind, params, t + s) for s in (0.0, h, -h))
        for value, rate in (("p", "v"), ("v", "a"), ("omega", "omega_dot")):
            np.testing.assert_allclose(d[rate], (dp[value] - dm[value]) / (2 * h), rtol=0, atol=1e-8)
        np.testing.assert_allclose(d["omega"], _vee((dp["R"] - dm["R"]) / (2 * h) @ d["R"].T), rtol=0, atol=1e-8)
        np.testing.assert_allclose(d["phi"][1:], (dp["phi"][:2] - dm["phi"][:2]) / (2 * h), rtol=0, atol=1e-8)
        np.testing.assert_allclose(d["R"] @ d["R"].T, np.eye(3), rtol=0, atol=1e-14)


@pytest.mark.parametrize("name", ["circle", "circle_turning", "setpoint", "lemniscate"])
def test_the_planar_kinds_are_the_paper_arms_motion_in_the_plane(name):
    kind, params = KINDS[name]
    for t in (0.0, 1.0, 4.4):
        d, (p, pd, pdd) = desired_pose(kind, params, t), desired_motion(kind, tuple(params[:5]), t)
        for ours, theirs in ((d["p"], p), (d["v"], pd), (d["a"], pdd)):
            assert ours[:2].tolist() == list(theirs) and ours[2] == 0.0
        turning = name == "circle_turning"
        assert d["phi"][0] == pytest.approx(params[5] + (params[3] * t if turning else 0.0), abs=1e-15)
        np.testing.assert_allclose(d["R"], rotation((0, 0, 1), d["phi"][0]), atol=1e-15)


def test_the_3d_circle_lies_in_its_plane_and_is_the_planar_circle_for_a_vertical_normal():
    _, params = KINDS["circle3d"]
    centre = params[:3]
    for t in np.linspace(0.0, 7.0, 50):
        p = desired_pose(CIRCLE_3D, params, t)["p"]
        assert (p - centre) @ NORMAL == pytest.approx(0.0, abs=1e-15)
        assert np.linalg.norm(p - centre) == pytest.approx(0.15, abs=1e-15)
    flat = spatial(CIRCLE_3D, (0.0, 0.0, 1.0), [0.15, 1.0, 0.3], np.eye(3))
    flat[:3] = 0.4, 0.4, 0.0
    for t in (0.0, 2.5, 6.0):
        np.testing.assert_allclose(desired_pose(CIRCLE_3D, flat, t)["p"][:2],
                                   desired_pose(CIRCLE, [0.4, 0.4, 0.15, 1.0, 0.3], t)["p"][:2], rtol=0, atol=1e-16)
    _, turning = KINDS["circle3d_turning"]
    period = 2 * np.pi / 1.4
    np.testing.assert_allclose(desired_pose(CIRCLE_3D, turning, 0.0)["R"], R0, atol=1e-15)
    np.testing.assert_allclose(desired_pose(CIRCLE_3D, turning, period)["R"], R0, atol=1e-14)
    np.testing.assert_allclose(desired_pose(CIRCLE_3D, turning, 0.3)["omega"], 1.4 * NORMAL, atol=1e-15)


def test_the_figure8_size_period_and_shape():
    _, params = KINDS["figure8"]
    centre, (u, v) = params[:3], plane_basis((1.0, 0.0, 0.0))
    np.testing.assert_allclose([u, v], [[0, 1, 0], [0, 0, 1]], atol=0)  # a vertical plane: y wide, z high
    t = np.linspace(0.0, 2.0, 4001)
    p = np.array([desired_pose(FIGURE8, params, s)["p"] for s in t]) - centre
    assert np.abs(p @ (1.0, 0.0, 0.0)).max() == 0.0
    assert (p @ u).max() == pytest.approx(0.1, rel=1e-9) and (p @ v).max() == pytest.approx(0.05, rel=1e-9)
    np.testing.assert_allclose(p[[0, 2000, 4000]], 0.0, atol=1e-16)  # the crossing, at t = 0, T/2, T = 2 s
    np.testing.assert_allclose(desired_pose(FIGURE8, params, 0.3)["p"], desired_pose(FIGURE8, params, 2.3)["p"],
                               atol=1e-15)


@pytest.mark.parametrize("normal", [(0, 0, 1), (1, 0, 0), (0, 1, 0), (0.0, 0.6, 0.8), (-0.48, 0.6, 0.64)])
def test_the_plane_basis_is_orthonormal_and_right_handed(normal):
    n = np.asarray(normal, float)
    u, v = plane_basis(n)
    np.testing.assert_allclose(np.array([u, v, n]) @ np.array([u, v, n]).T, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(np.cross(u, v), n, atol=1e-15)

