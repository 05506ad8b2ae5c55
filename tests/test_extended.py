"""The extended task of the generic core (model.extended) against independent oracles, Eqs (2.8)-(2.10).

- n = 3 (r = 1): the paper's closed forms of model.kinematics give the same f, extended Jacobian, its
  q-derivative and J-dot qd to 1e-12, with the unit N and with the plain cross product.
- n = 3..7: N (r = 1) is orthogonal to the rows of j; the reduced-gradient basis Z (r > 1) is annihilated by j,
  has full rank r and spans the null space that the SVD of j gives.
- n = 4..7: central finite differences of f give J, of J give dJ/dq, and d(J qd)/dt along qd gives J-dot qd.
"""

from __future__ import annotations

import numpy as np
import pytest

from tsm_pipeline.model import kinematics
from tsm_pipeline.model.chain import planar_chain
from tsm_pipeline.model.extended import extended_task, task_data

LENGTHS = (0.4, 0.36, 0.3, 0.28, 0.25, 0.22, 0.2)


def arm(n: int):
    lengths = np.array(LENGTHS[:n])
    return planar_chain(lengths, 1.0, lengths / 2, lengths**2 / 12)


def states(rng, n, count):
    """(q, qd, q_rest, c_A K_A): postures over full turns (the basis is singular on a null set only)."""
    return [(rng.uniform(-np.pi, np.pi, n), rng.uniform(-3, 3, n), rng.uniform(-1, 1, n), rng.uniform(0.01, 0.2, n))
            for _ in range(count)]


@pytest.mark.parametrize("normalized", [True, False])
def test_generic_3r_extended_task_is_the_closed_form(normalized, rng):
    """f = (p_e, N dA/dq), J, dJ/dq and J-dot qd of (2.10) for n = 3 = model.kinematics, to 1e-12 of their size."""
    X = np.array(LENGTHS[:3])
    chain = arm(3)
    worst = dict.fromkeys(["f", "J", "dJ", "Jdot_qd"], 0.0)
    for q, qd, q_rest, cK in states(rng, 3, 100):
        t = extended_task(chain, q, q_rest, cK, normalized, qd)
        dJ = kinematics.extended_jacobian_dq(q, X, q_rest, cK, normalized)
        for name, ours, theirs in (("f", t.f, kinematics.extended_task(q, X, q_rest, cK, normalized)),
                                   ("J", t.J, kinematics.extended_jacobian(q, X, q_rest, cK, normalized)),
                                   ("dJ", t.dJ, dJ), ("Jdot_qd", t.ad, (dJ @ qd) @ qd)):
            worst[name] = max(worst[name], float(np.abs(ours - theirs).max() / np.abs(theirs).max()))
        np.testing.assert_allclose(t.Z[:, 0], kinematics.null_space_row(q, X, normalized), rtol=1e-12, atol=1e-15)
    assert max(worst.values()) < 1e-12, worst


@pytest.mark.parametrize("n", [3, 4, 5, 6, 7])
def test_the_basis_spans_the_null_space_of_j(n, rng):
    """j Z = 0, rank Z = r = n - 2, and Z's columns lie in (and so span) the SVD's null space of j (2.8)."""
    chain = arm(n)
    for q, _, q_rest, cK in states(rng, n, 20):
        t = extended_task(chain, q, q_rest, cK)
        j, Z = t.J[:2], t.Z
        assert Z.shape == (n, n - 2)
        np.testing.assert_allclose(j @ Z, 0.0, atol=1e-13 * np.abs(Z).max())
        _, sv, Vt = np.linalg.svd(j)
        null = Vt[2:].T  # orthonormal basis of the null space of j
        np.testing.assert_allclose(null @ (null.T @ Z), Z, atol=1e-12 * np.abs(Z).max())
        assert np.linalg.matrix_rank(Z, tol=1e-9 * np.abs(Z).max()) == n - 2
        # e^a = Z^T grad A: zero exactly when grad A is orthogonal to the null space of j
        np.testing.assert_allclose(t.f[2:], Z.T @ (cK * (q - q_rest)), rtol=1e-13, atol=1e-16)
    if n == 3:
        np.testing.assert_allclose(np.linalg.norm(Z[:, 0]), 1.0, rtol=1e-14)  # the unit N by default


def _f_and_J(chain, q, q_rest, cK):
    t = extended_task(chain, q, q_rest, cK)
    return t.f.copy(), t.J.copy()


@pytest.mark.parametrize("n", [4, 5, 6, 7])
def test_extended_jacobian_and_its_derivatives_match_finite_differences(n):
    """J = df/dq, dJ/dq and J-dot qd = d(J qd)/dt along qd (reduced-gradient basis), by central differences."""
    chain, h = arm(n), 1e-6
    rng = np.random.default_rng(40 + n)
    for q, qd, q_rest, cK in states(rng, n, 20):
        t = extended_task(chain, q, q_rest, cK, qd=qd)
        if np.abs(t.Z).max() > 10.0:  # near det j_B = 0 (docs/interpretation.md) differences lose their digits
            continue
        fd_J, fd_dJ = np.zeros((n, n)), np.zeros((n, n, n))
        for k, e in enumerate(np.eye(n) * h):
            (fp, Jp), (fm, Jm) = _f_and_J(chain, q + e, q_rest, cK), _f_and_J(chain, q - e, q_rest, cK)
            fd_J[:, k] = (fp - fm) / (2 * h)
            fd_dJ[:, :, k] = (Jp - Jm) / (2 * h)
        scale = np.abs(t.J).max()
        np.testing.assert_allclose(t.J, fd_J, atol=1e-7 * scale)
        np.testing.assert_allclose(t.dJ, fd_dJ, atol=1e-7 * np.abs(t.dJ).max())
        fd_Jdot = (_f_and_J(chain, q + h * qd, q_rest, cK)[1] - _f_and_J(chain, q - h * qd, q_rest, cK)[1]) / (2 * h)
        np.testing.assert_allclose(t.ad, fd_Jdot @ qd, atol=1e-7 * np.abs(t.ad).max())


def test_the_position_task_needs_redundancy():
    with pytest.raises(ValueError, match=r"needs n >= 3 joints .* got n = 2"):
        task_data(2)
