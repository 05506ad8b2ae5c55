"""The paper's TSM law over n joints on arrays, Section 3: the law of ``control.tsm`` for a serial chain.

The same mechanism and options as ``control.tsm.tsm_law`` (the ``Tsm`` record of ``controllers.tsm``):
objective on (task e = (e^e, e^a), nt = n components with the square extended Jacobian of
``model.extended``) or off (e^e, nt = m, the task's dimension, (3.25)-(3.26)); unit-vector (3.12),
boundary-layer (3.23) or implicit switching. The bounds E (2.14), alpha_0 (2.4), the Jacobian-norm bounds
(2.15) and W (3.9) take the norms of the n-vectors q - q(0), q - q_rest and qd; the sums run in the order of
``control.tsm``'s, so for n = 3 the law is the closed form's on the same inputs.

Vectors are arrays; the law writes v (n,), the integrand w (nt,) and s (nt,) into arrays the caller owns.
"""

from __future__ import annotations

import math

from ..model.extended import error_jacobian, transpose_times
from ..model.jit import kernel, leaf
from .redundancy_serial import extended, extended_dq
from .tsm import sig, switching_scale


@leaf
def _integrand(e, ed, lambda0, alpha1, lambda1, alpha2):
    """lambda0 sig(e)^alpha1 + lambda1 sig(e-dot)^alpha2 for one task component, Eq. (3.10)."""
    return lambda0 * sig(e, alpha1) + lambda1 * sig(ed, alpha2)


@kernel
def norm(x, n):
    """||x[:n]||."""
    acc = 0.0
    for i in range(n):
        acc += x[i] * x[i]
    return math.sqrt(acc)


@kernel
def distance(x, y, n):
    """||x[:n] - y[:n]||."""
    acc = 0.0
    for i in range(n):
        acc += (x[i] - y[i]) ** 2
    return math.sqrt(acc)


@kernel
def bound_E(q, qd, q_init, bnd, n):
    """E = c1 ||qd||^2 + c2 + alpha_0 of Eq. (2.14) over n joints, with the bar estimates ``bnd.dbar`` in
    alpha_0 = d0 ||q - q(0)|| + d1 ||qd|| + d2 + d3 exp(-d4 ||qd||^2), Eq. (2.4)."""
    nqd = norm(qd, n)
    dbar = bnd.dbar
    a0 = dbar[0] * distance(q, q_init, n) + dbar[1] * nqd + dbar[2] + dbar[3] * math.exp(-dbar[4] * nqd * nqd)
    return bnd.c1 * nqd * nqd + bnd.c2 + a0


@kernel
def tsm_serial_law(q, qd, e, ed, pdd, integral, data_hat, task_hat, obj, norms, q_init, q_rest, ctl, bnd, n, m, v, w,
                   s):
    """Torque v = J_hat^T u of an n-joint chain, Eqs (3.10), (3.12)/(3.23), (3.13); objective off (3.25)-(3.26).

    ``e``, ``ed`` the task error and its rate, ``pdd`` the task's desired acceleration (p_d^e'' of the m task rows,
    ``model.extended.task_error``, then zeros for e^a), ``integral`` the integral term of s (3.10), J_hat the
    estimated task Jacobian (its first nt rows) in ``task_hat`` (``model.extended.transpose_times``: for r > 1 its
    rows d e^a/dq act through the basis of ``data_hat``, ``task_hat``),
    ``norms`` = (||J_hat||_F, ||dJ_hat/dq||_F) (read with ``ctl.true_norms``), otherwise the bounds (2.15)
    c3 + c4 ||q - q_rest||, c5 + c6 ||q - q_rest|| (without objective c3, c5, Remark 8). nt = n with the objective,
    m without. Writes v (n,), w (nt,) = lambda0 sig(e)^alpha1 + lambda1 sig(e-dot)^alpha2 and s (nt,).
    """
    nt = n if ctl.with_objective else m
    # s = e-dot + int (lambda0 sig(e)^alpha1 + lambda1 sig(e-dot)^alpha2), Eq. (3.10)
    V2 = 0.0
    ns2 = 0.0
    for i in range(nt):
        wi = _integrand(e[i], ed[i], ctl.lambda0, ctl.alpha1, ctl.lambda1, ctl.alpha2)
        w[i] = wi
        V2 += (wi - pdd[i]) ** 2
        si = ed[i] + integral[i]
        s[i] = si
        ns2 += si * si
    V = math.sqrt(V2)
    E = bound_E(q, qd, q_init, bnd, n)
    if ctl.true_norms:
        nJ, ndJ = norms
    elif ctl.with_objective:
        r = distance(q, q_rest, n)
        nJ, ndJ = bnd.c3 + bnd.c4 * r, bnd.c5 + bnd.c6 * r
    else:
        nJ, ndJ = bnd.c3, bnd.c5
    nqd = norm(qd, n)
    W = nJ * bnd.Lambda_max * E + ndJ * nqd * nqd  # Eq. (3.9)
    gain = ctl.c / bnd.a * (V + W + ctl.c_prime)
    scale = switching_scale(math.sqrt(ns2), gain, ctl)  # u = scale s, (3.12)/(3.23)
    # v = J_hat^T u, Eq. (3.13)
    transpose_times(data_hat, task_hat, obj, s, nt, n, v)
    for k in range(n):
        v[k] *= scale


@kernel
def estimated_jacobian(run, work, R_d):
    """J_hat at the seen q with X_hat (``work.task_hat``; the spatial pose's orientation rows E_hat J_omega_hat
    against R_d, ``model.extended.error_jacobian``), and (||J_hat||_F, ||dJ_hat/dq||_F) with ``true_norms`` (dJ_hat/dq
    of the kinematic rows: E's own q-derivative is left out, ||E||_2 = 1)."""
    ctl, hat = run.ctl, work.task_hat
    n = run.chain.n
    # v = J_hat^T u needs the rows d e^a/dq as a matrix only for ||J_hat||_F (``model.extended.transpose_times``)
    extended(run.chain_hat, work.data_hat, hat, run.objective, work.q, ctl.with_objective, ctl.true_norms)
    error_jacobian(work.data_hat, hat, run.objective, R_d, n)
    if not ctl.true_norms:
        return 0.0, 0.0
    nt = n if ctl.with_objective else len(run.objective.rows)
    extended_dq(run.chain_hat, work.data_hat, hat, run.objective, work.qd, ctl.with_objective)
    nJ = ndJ = 0.0
    for i in range(nt):
        for k in range(n):
            nJ += hat.J[i, k] * hat.J[i, k]
            for l in range(n):
                ndJ += hat.dJ[i, k, l] * hat.dJ[i, k, l]
    return math.sqrt(nJ), math.sqrt(ndJ)


@kernel
def serial_step(run, work, pt):
    """The TSM law as the generic loop calls every controller (``sim.serial_loop``): J_hat, then v, w and s into
    ``work``, Eqs (3.10)-(3.13); the sensor wrote e, e-dot and the task's desired acceleration pdd."""
    norms = estimated_jacobian(run, work, pt[3])
    tsm_serial_law(work.q, work.qd, work.e, work.ed, work.pdd, work.integral, work.data_hat, work.task_hat,
                   run.objective, norms, run.q_init, run.objective.q_rest, run.ctl, run.bounds, run.chain.n,
                   len(run.objective.rows), work.v, work.w, work.s)
