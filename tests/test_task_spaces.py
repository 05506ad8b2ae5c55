"""The extended task of every task space (model.extended, model.null_space) against oracles, Eqs (2.8)-(2.10).

Task spaces: the planar pose (x, y, phi), m = 3, on planar 4R (r = 1) and 6R (r = 3) arms; the spatial position
(x, y, z), m = 3, on random spatial 4R (r = 1) and 7R (r = 4) chains; the spatial pose, m = 6, on random 7R chains
(r = 1), with unaligned and mixed RX/RY/RZ axes (``pin_chains.pin_spatial``).

- j is the frame Jacobian's task rows (linear rows, then angular; the planar angle's row is the angular z row).
- r = 1: N, the generalised cross product of the m rows of j, is orthogonal to every row of j to 1e-12, parallel to
  the SVD's null-space vector of j, and unnormalised it is det[j; e_k^T] (numpy's determinant) with ||N||^2 =
  det(j j^T) (Cauchy-Binet).
- r > 1: the reduced-gradient basis Z has j Z = 0, rank r and lies in the SVD's null space of j; its basic joints
  (chosen at q(0)) give the best-conditioned j_B, away from a partition that is singular at every posture (the
  first three joints of a spherical shoulder).
- Central finite differences: of f and of the frame's rotation give J (its orientation rows are J_omega: dR/dq_k R^T
  = S(J_omega[:, k])), of J give dJ/dq (so the second derivatives of j, linear and angular, through the Hessian of
  e^a), and d(J qd)/dt along qd gives J-dot qd.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from arms import arm7  # noqa: E402
from pin_chains import chain_from_pinocchio, pin_spatial  # noqa: E402

from tsm_pipeline.model import serial as se  # noqa: E402
from tsm_pipeline.model.chain import RX, RY, RZ, UNALIGNED, chain_data, planar_chain  # noqa: E402
from tsm_pipeline.model.extended import (  # noqa: E402
    PLANAR_POSE,
    PLANAR_POSITION,
    SPATIAL_POSE,
    SPATIAL_POSITION,
    TASK_DIMENSION,
    basic_joints,
    extended_task,
    task_data,
    task_error_into,
    task_objective,
    transpose_times_into,
)
from tsm_pipeline.model.trajectories import CIRCLE_3D, N_PARAMS, desired_task  # noqa: E402

ROWS = {PLANAR_POSE: [0, 1, 5], SPATIAL_POSITION: [0, 1, 2], SPATIAL_POSE: [0, 1, 2, 3, 4, 5]}


def _planar(n: int):
    lengths = np.linspace(0.4, 0.2, n)
    return planar_chain(lengths, 1.0, lengths / 2, lengths**2 / 12)


def _spatial(seed: int, kinds):
    return chain_from_pinocchio(*pin_spatial(np.random.default_rng(seed), kinds))


CASES = {
    "planar4_pose": (_planar(4), PLANAR_POSE),
    "planar6_pose": (_planar(6), PLANAR_POSE),
    "spatial4_position": (_spatial(1, [RZ, UNALIGNED, RY, RX]), SPATIAL_POSITION),
    "spatial7_position": (_spatial(2, [RZ, RY, RX, UNALIGNED, RZ, RX, RY]), SPATIAL_POSITION),
    "spatial7_pose_mixed": (_spatial(3, [RZ, RY, RX, UNALIGNED, RZ, RX, RY]), SPATIAL_POSE),
    "spatial7_pose_unaligned": (_spatial(4, [UNALIGNED] * 7), SPATIAL_POSE),
}


def states(rng, n, count):
    """(q, qd, q_rest, c_A K_A): postures over full turns (the bases are singular on a null set only)."""
    return [(rng.uniform(-np.pi, np.pi, n), rng.uniform(-3, 3, n), rng.uniform(-1, 1, n), rng.uniform(0.01, 0.2, n))
            for _ in range(count)]


@pytest.mark.parametrize("case", list(CASES))
def test_j_is_the_frame_jacobians_task_rows(case, rng):
    chain, space = CASES[case]
    for q, qd, q_rest, cK in states(rng, chain.n, 5):
        t = extended_task(chain, q, q_rest, cK, space=space)
        J6 = se.jacobians(chain, q, qd)[0]
        # (a planar chain's task takes the planar kinematics, se.jacobians the 3-D sweep: roundoff apart)
        np.testing.assert_allclose(t.J[:TASK_DIMENSION[space]], J6[ROWS[space]], rtol=0, atol=1e-14)


@pytest.mark.parametrize("case", [c for c in CASES if CASES[c][0].n - TASK_DIMENSION[CASES[c][1]] == 1])
def test_n_is_the_generalised_cross_product_orthogonal_to_j_and_its_svd_null_vector(case, rng):
    """r = 1: j N = 0 row by row to 1e-12, N along the SVD's null-space vector and N_k = det[j; e_k^T] to 1e-12,
    ||N||^2 = det(j j^T) to 1e-10 (numpy's determinant of the Gram matrix squares j's condition)."""
    chain, space = CASES[case]
    n, m = chain.n, TASK_DIMENSION[space]
    worst = dict.fromkeys(["orthogonal", "parallel", "cofactors", "cauchy_binet", "unit"], 0.0)
    for q, _, q_rest, cK in states(rng, n, 100):
        N = extended_task(chain, q, q_rest, cK, normalized=False, space=space).Z[:, 0].copy()
        unit = extended_task(chain, q, q_rest, cK, space=space).Z[:, 0]
        j = extended_task(chain, q, q_rest, cK, space=space).J[:m]
        for row in j:
            worst["orthogonal"] = max(worst["orthogonal"], abs(row @ N) / (np.linalg.norm(row) * np.linalg.norm(N)))
        null = np.linalg.svd(j)[2][-1]
        worst["parallel"] = max(worst["parallel"], 1.0 - abs(null @ N) / np.linalg.norm(N))
        cof = np.array([np.linalg.det(np.vstack([j, np.eye(n)[k]])) for k in range(n)])
        worst["cofactors"] = max(worst["cofactors"], np.abs(N - cof).max() / np.abs(cof).max())
        gram = np.linalg.det(j @ j.T)
        worst["cauchy_binet"] = max(worst["cauchy_binet"], abs(N @ N - gram) / gram)
        worst["unit"] = max(worst["unit"], abs(np.linalg.norm(unit) - 1.0) + np.abs(unit - N / np.linalg.norm(N)).max())
    assert worst.pop("cauchy_binet") < 1e-10 and max(worst.values()) < 1e-12, worst


@pytest.mark.parametrize("case", [c for c in CASES if CASES[c][0].n - TASK_DIMENSION[CASES[c][1]] > 1])
def test_the_reduced_gradient_basis_spans_the_null_space_of_j(case, rng):
    """r > 1: j Z = 0, Z = [-j_B^-1 j_R; I] has rank r and lies in the SVD's null space of j."""
    chain, space = CASES[case]
    n, m = chain.n, TASK_DIMENSION[space]
    for q, _, q_rest, cK in states(rng, n, 50):
        t = extended_task(chain, q, q_rest, cK, space=space)
        j, Z = t.J[:m], t.Z
        assert Z.shape == (n, n - m)
        np.testing.assert_array_equal(Z[m:], np.eye(n - m))
        np.testing.assert_allclose(j @ Z, 0.0, atol=1e-12 * np.abs(j).max() * np.abs(Z).max())
        null = np.linalg.svd(j)[2][m:].T
        np.testing.assert_allclose(null @ (null.T @ Z), Z, atol=1e-11 * np.abs(Z).max())
        np.testing.assert_allclose(t.f[m:], Z.T @ (cK * (q - q_rest)), rtol=1e-13, atol=1e-16)


def _vee(S):
    return np.array([S[2, 1], S[0, 2], S[1, 0]])


def _task(chain, space, q, q_rest, cK, normalized):
    t = extended_task(chain, q, q_rest, cK, normalized, space=space)
    return t.f.copy(), t.J.copy(), se.frames(chain, q)[2].copy()


@pytest.mark.parametrize("normalized", [True, False])
@pytest.mark.parametrize("case", list(CASES))
def test_the_extended_jacobian_and_its_derivatives_match_finite_differences(case, normalized):
    """J = df/dq (orientation rows: dR/dq_k R^T = S(J_omega[:, k])), dJ/dq and J-dot qd = d(J qd)/dt along qd, by
    central differences: the second derivatives of j (linear and angular rows) enter through the Hessian of e^a."""
    chain, space = CASES[case]
    n, m, h = chain.n, TASK_DIMENSION[space], 1e-6
    orientation = ROWS[space][3:] if space == SPATIAL_POSE else []
    rng = np.random.default_rng(sum(map(ord, case)))
    checked = 0
    for q, qd, q_rest, cK in states(rng, n, 12):
        t = extended_task(chain, q, q_rest, cK, normalized, qd=qd, space=space)
        near = np.linalg.svd(t.J[:m], compute_uv=False)[-1] < 0.02 or (n - m > 1 and np.abs(t.Z).max() > 10.0)
        if near:  # near the basis' singular set (j's, or det j_B = 0) the differences lose their digits
            continue
        R = se.frames(chain, q)[2].copy()
        fd_J, fd_dJ = np.zeros((n, n)), np.zeros((n, n, n))
        for k, e in enumerate(np.eye(n) * h):
            (fp, Jp, Rp), (fm, Jm, Rm) = _task(chain, space, q + e, q_rest, cK, normalized), _task(
                chain, space, q - e, q_rest, cK, normalized)
            fd_J[:, k] = (fp - fm) / (2 * h)
            if orientation:
                fd_J[3:6, k] = _vee((Rp - Rm) / (2 * h) @ R.T)
            fd_dJ[:, :, k] = (Jp - Jm) / (2 * h)
        np.testing.assert_allclose(t.J, fd_J, atol=1e-7 * np.abs(t.J).max())
        np.testing.assert_allclose(t.dJ, fd_dJ, atol=1e-7 * np.abs(t.dJ).max())
        Jp, Jm = _task(chain, space, q + h * qd, q_rest, cK, normalized)[1], _task(chain, space, q - h * qd, q_rest, cK,
                                                                                   normalized)[1]
        np.testing.assert_allclose(t.ad, (Jp - Jm) / (2 * h) @ qd, atol=1e-7 * np.abs(t.ad).max())
        assert np.abs(t.dJ[m:]).max() > 0.0
        checked += 1
    assert checked >= 6


def test_the_basic_joints_are_the_best_conditioned_partition_not_a_singular_shoulder(rng):
    """On an arm whose first three axes meet in a point, j_B = j[:, :3] of the position task is singular at every
    posture (each column is a_i x (p_e - shoulder), normal to the same vector); ``basic_joints`` takes the three
    columns with the largest least singular value, and the basis on them is regular along the way."""
    chain = arm7()
    q0 = np.array([0.3, 0.6, 0.5, -1.2, 0.4, 0.9, 0.2])
    basic = basic_joints(chain, q0, SPATIAL_POSITION)
    assert sorted(basic.tolist()) == list(range(7))
    j = se.jacobians(chain, q0, np.zeros(7))[0][:3]
    least = {c: np.linalg.svd(j[:, list(c)], compute_uv=False)[-1]
             for c in ((a, b, d) for a in range(7) for b in range(a + 1, 7) for d in range(b + 1, 7))}
    assert least[tuple(basic[:3])] == max(least.values()) > 0.1
    for q, *_ in states(rng, 7, 20):
        j = se.jacobians(chain, q, np.zeros(7))[0][:3]
        assert np.linalg.svd(j[:, :3], compute_uv=False)[-1] < 1e-12 * np.abs(j).max()
    t = extended_task(chain, q0, q0, 0.05, space=SPATIAL_POSITION, basic=basic)
    np.testing.assert_allclose(t.J[:3] @ t.Z, 0.0, atol=1e-13)
    np.testing.assert_array_equal(t.Z[basic[3:]], np.eye(4))
    assert np.abs(t.Z).max() < 10.0


RATE_CASES = {"planar5_position": (_planar(5), PLANAR_POSITION), "planar6_pose": CASES["planar6_pose"],
              "spatial7_position": CASES["spatial7_position"],
              "spatial8_pose": (_spatial(5, [RZ, RY, RX, UNALIGNED, RZ, RX, RY, UNALIGNED]), SPATIAL_POSE)}


@pytest.mark.parametrize("case", list(RATE_CASES))
def test_the_basis_operators_are_the_extended_jacobian_without_forming_its_rows(case, rng):
    """r > 1: the sensor's e^a-dot and the transpose law's J^T y act through Z, h = j_B^-T g_B and the frames
    (``null_space.reduced_gradient_rate``, ``reduced_gradient_transpose``, ``serial.jacobian_derivative_along``),
    without dZ or the kinematic Hessian. Oracle: the same products with the extended Jacobian formed row by row from
    dZ over the Hessian (its rows match finite differences, above), to 1e-12 of their scale, with the kernels' dZ
    (``full``) formed or not."""
    chain, space = RATE_CASES[case]
    n, m = chain.n, TASK_DIMENSION[space]
    pt = desired_task(CIRCLE_3D, np.zeros(N_PARAMS), 0.0)
    checked = 0
    for q, qd, q_rest, cK in states(rng, n, 30):
        J = extended_task(chain, q, q_rest, cK, space=space).J.copy()  # rows d e^a/dq from dZ
        if np.abs(extended_task(chain, q, q_rest, cK, space=space).Z).max() > 1e3:
            continue  # det j_B near 0: both sides lose their digits
        obj = task_objective(q_rest, cK, space=space)
        e, ed, pdd = np.zeros(n), np.zeros(n), np.zeros(n)
        task_error_into(chain, chain_data(chain), task_data(n, m), obj, q, qd, pt, e, ed, pdd)
        np.testing.assert_allclose(ed[m:], J[m:] @ qd, rtol=0, atol=1e-12 * np.abs(J).max() * np.abs(qd).max())
        y = rng.standard_normal(n)
        for full in (True, False):
            out = np.zeros(n)
            transpose_times_into(chain, chain_data(chain), task_data(n, m), obj, q, y, n, full, out)
            np.testing.assert_allclose(out, J.T @ y, rtol=0, atol=1e-12 * np.abs(J).max() * np.abs(y).max())
        checked += 1
    assert checked >= 20
