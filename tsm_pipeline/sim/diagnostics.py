"""The hypotheses of Theorem 1 evaluated along a recorded motion, instead of assumed (docs/interpretation.md).

Each quantity is paired with the bound the controller was given:

- ||J||_F and ||dJ/dq||_F (true kinematics) against c3 + c4 ||q - q_rest|| and c5 + c6 ||q - q_rest|| (2.15);
- ||M^-1||_F against Lambda_max (2.13);
- lambda_min(J_hat M^-1 J_hat^T) against a (3.3);
- ||J_hat - J||_F against a delta / (Lambda_max ||J||_F) (3.4), delta = 1 - 1/c, the largest delta
  that Theorem 1's c > 1/(1 - delta) admits. ||J||_F is the true norm, not its max over [X_l, X_u]:
  that makes the right side larger, so a violation found here is a violation of (3.4);
- ||D|| against alpha_0 (2.2)-(2.4);
- det J of the true extended Jacobian (singularities of the extended task).

J is the task Jacobian of the run: the extended one, or j when the TSM controller runs without A.
"""

from __future__ import annotations

import math

import numpy as np

from ..config.schemas import PaperArm, RunConfig
from ..model.dynamics import friction_terms, mass_entries, solve_spd3, trig3
from ..model.jit import entry, kernel
from ..model.kinematics import extended_jacobian_dq_into, extended_kinematics, frobenius_rows, link_trig, tail_sums
from .audit import audit_constants, paired_with_bounds
from .compile import bounds_params, model_params


@kernel
def _det3(J):
    return (J[0][0] * (J[1][1] * J[2][2] - J[1][2] * J[2][1]) - J[0][1] * (J[1][0] * J[2][2] - J[1][2] * J[2][0])
            + J[0][2] * (J[1][0] * J[2][1] - J[1][1] * J[2][0]))


@kernel
def _lambda_min(A, n):
    """Smallest eigenvalue of the symmetric n x n (n <= 3) array A, by cyclic Jacobi rotations (A is overwritten).

    Sweeps until the off-diagonal part is below 1e-18 of the diagonal's (quadratic convergence: a few sweeps).
    """
    for _ in range(20):
        off = diag = 0.0
        for i in range(n):
            diag += A[i, i] * A[i, i]
            for j in range(i + 1, n):
                off += A[i, j] * A[i, j]
        if off <= 1e-36 * diag:
            break
        for p in range(n):
            for r in range(p + 1, n):
                if A[p, r] == 0.0:
                    continue
                theta = (A[r, r] - A[p, p]) / (2.0 * A[p, r])
                t = math.copysign(1.0, theta) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(n):  # A <- A R, then A <- R^T A
                    akp, akr = A[k, p], A[k, r]
                    A[k, p], A[k, r] = c * akp - s * akr, s * akp + c * akr
                for k in range(n):
                    apk, ark = A[p, k], A[r, k]
                    A[p, k], A[r, k] = c * apk - s * ark, s * apk + c * ark
    lo = A[0, 0]
    for i in range(1, n):
        lo = min(lo, A[i, i])
    return lo


@entry
def _along_motion(q, qd, m, with_obj, J, J_hat, norm_dJ, Minv, norm_D, det_J, lambda_min):
    """Per sample: task Jacobians J (true) and J_hat (2.10), ||dJ/dq||_F, M^-1 (4.2), ||D|| (2.3),
    det of the true extended J and lambda_min(J_hat M^-1 J_hat^T) (3.3)."""
    nt = J.shape[1]
    dJ, A = np.empty((3, 3, 3)), np.empty((3, 3))
    for i in range(q.shape[0]):
        qi, qdi = (q[i, 0], q[i, 1], q[i, 2]), (qd[i, 0], qd[i, 1], qd[i, 2])
        trig = link_trig(qi)
        _, Jh = extended_kinematics(trig, qi, m.X_hat, m.objective, with_obj)
        _, Jt = extended_kinematics(trig, qi, m.X, m.objective, True)
        for a in range(nt):
            for b in range(3):
                J_hat[i, a, b] = Jh[a][b]
                J[i, a, b] = Jt[a][b]
        det_J[i] = _det3(Jt)
        extended_jacobian_dq_into(tail_sums(trig, m.X), qi, m.objective, with_obj, dJ)
        norm_dJ[i] = frobenius_rows(dJ, nt)
        t = trig3(qi[0], qi[1], qi[2])
        m11, m12, m13, m22, m23, m33 = mass_entries(m.Y, t[2], t[4], t[8])
        for k, e in enumerate(((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))):
            col = solve_spd3(m11, m12, m13, m22, m23, m33, e[0], e[1], e[2])
            for a in range(3):
                Minv[i, a, k] = col[a]
        for a in range(nt):  # J_hat M^-1 J_hat^T
            for b in range(nt):
                acc = 0.0
                for k in range(3):
                    for l in range(3):
                        acc += Jh[a][k] * Minv[i, k, l] * Jh[b][l]
                A[a, b] = acc
        lambda_min[i] = _lambda_min(A, nt)
        D = friction_terms(qi, qdi, m.q_init, m.d)
        norm_D[i] = math.sqrt(D[0] ** 2 + D[1] ** 2 + D[2] ** 2)


def assumption_diagnostics(cfg: RunConfig, t: np.ndarray, q: np.ndarray, qd: np.ndarray) -> dict[str, np.ndarray]:
    """Per-sample diagnostics, each (N,), keyed by the names of ``contract.DIAGNOSTICS`` (in its order); a planar
    arm's and a URDF arm's on the generic core (``serial_diagnostics``)."""
    if not isinstance(cfg.robot, PaperArm):
        from .serial_diagnostics import serial_diagnostics  # here: it imports the generic core

        return serial_diagnostics(cfg, t, q, qd)
    m = model_params(cfg)
    b = bounds_params(cfg)
    with_obj, delta = audit_constants(cfg.controller)
    n_s, nt = t.shape[0], 3 if with_obj else 2
    q, qd = np.ascontiguousarray(q, float), np.ascontiguousarray(qd, float)
    J, J_hat = np.empty((n_s, nt, 3)), np.empty((n_s, nt, 3))
    norm_dJ, Minv, norm_D = np.empty(n_s), np.empty((n_s, 3, 3)), np.empty(n_s)
    det_J, lambda_min = np.empty(n_s), np.empty(n_s)
    _along_motion(q, qd, m, with_obj, J, J_hat, norm_dJ, Minv, norm_D, det_J, lambda_min)
    return paired_with_bounds(q, qd, m.q_init, m.objective.q_rest, b, with_obj, delta, J, J_hat, norm_dJ, Minv,
                              lambda_min, norm_D, det_J)
