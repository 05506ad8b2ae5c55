"""The paper's terminal-sliding-mode controller with estimated transpose Jacobian, Section 3.

One mechanism with three orthogonal options (``controllers.tsm.Tsm``):

- objective on: task e = (e^e, e^a) with the extended Jacobian, Eqs (3.10), (3.12)-(3.13);
  objective off: task e^e with j, Eqs (3.25)-(3.26);
- switching: unit vector s/||s|| (3.12), boundary layer s/epsilon inside ||s|| < epsilon (3.23), or
  the implicit Euler discretisation of the unit vector (Acary & Brogliato 2010), the layer of (3.23)
  with epsilon_k = h b g_k (``implicit_unit_scale``);
- velocities: exact, or the Levant differentiators' estimates (3.27)-(3.30), chosen by the caller,
  which passes the velocities to use.

Task vectors are 3-tuples. Without the objective their third component and the third row of
J_hat are 0, which leaves every sum of the law unchanged: the two-dimensional law of (3.25)-(3.26).
"""

from __future__ import annotations

import math
from collections import namedtuple

from ..model.bounds import bound_E, bound_W, jacobian_norm_bounds
from ..model.jit import kernel, leaf
from ..model.kinematics import extended_jacobian_dq_into, extended_kinematics, frobenius_rows, tail_sums

# What the controller sees at a control instant: positions, velocities, task error and its rate
# (each exact, measured or estimated), all 3-tuples.
Seen = namedtuple("Seen", ["q", "qd", "e", "ed"])


@leaf
def sig(x, p):
    """sig(x)^p = sign(x) |x|^p, with sign(0) = 0."""
    if x > 0.0:
        return x**p
    if x < 0.0:
        return -((-x) ** p)
    return 0.0


@leaf
def _integrand(e, ed, ctl):
    """lambda0 sig(e)^alpha1 + lambda1 sig(e-dot)^alpha2 for one task component, Eq. (3.10)."""
    return ctl.lambda0 * sig(e, ctl.alpha1) + ctl.lambda1 * sig(ed, ctl.alpha2)


@leaf
def _column_dot(J, s, k):
    """(J^T s)_k for J a tuple of three rows."""
    return J[0][k] * s[0] + J[1][k] * s[1] + J[2][k] * s[2]


@leaf
def implicit_unit_scale(ns, gain, hb):
    """The scalar k with u = k s of the implicit Euler step of u in -gain Sgn(s), Eq. (3.23) with eps = hb gain.

    Acary & Brogliato (Syst. Control Lett. 2010); Brogliato & Polyakov (IJRNC 2021). Over one
    control period h the nominal sliding dynamics are s_(k+1) = s_k + h (b u_k + phi_k) with the
    input matrix taken as b I (``hb`` = h b) and phi_k, unknown to the controller, left explicit.
    The implicit step asks u_k = -gain zeta with zeta in Sgn(s~), the set-valued unit vector (the
    unit ball at 0), at the predicted s~ = s_k - hb gain zeta:

    - ||s_k|| <= hb gain: s~ = 0 and zeta = s_k / (hb gain), inside the unit ball;
    - otherwise s~ = s_k (1 - hb gain / ||s_k||) and zeta = s_k / ||s_k||.

    So u_k = -gain s_k / max(||s_k||, hb gain): the boundary layer of (3.23) with width
    eps_k = h b gain set by the step and the gain, not tuned; it vanishes with h. ``ns`` = ||s_k||.
    Returns k (0 at s = 0).
    """
    den = max(ns, hb * gain)
    return -gain / den if den > 0.0 else 0.0


@kernel
def switching_scale(ns, gain, ctl):
    """The scalar k with u = k s of the switching of ``ctl`` (a Tsm record, or the generic core's), ``ns`` = ||s||,
    ``gain`` = (c/a)(V + W + c').

    Unit vector, Eq. (3.12): u = -gain s/||s||; the boundary layer of Eq. (3.23): u = -gain s/epsilon inside
    ||s|| < epsilon; implicit: the layer of (3.23) with epsilon_k = h b gain (``implicit_unit_scale``).
    Returns k (0 at s = 0 with the unit vector).
    """
    if ctl.implicit:
        return implicit_unit_scale(ns, gain, ctl.hb)
    if ctl.boundary_layer and ns < ctl.epsilon:
        return -gain / ctl.epsilon
    if ns > 0.0:
        return -gain / ns
    return 0.0


@kernel
def tsm_law(seen, pdd, integral, J_hat, norms, ctl, bnd, m):
    """Torque v = J_hat^T u, Eqs (3.10), (3.12)/(3.23), (3.13); with objective off (3.25)-(3.26).

    ``seen`` is what the controller sees (``Seen``), ``pdd`` the task's desired acceleration
    (p_d^e'' with a 0 appended for e^a), ``integral`` the integral term of s (3.10), ``J_hat`` the
    estimated task Jacobian (rows), ``norms`` its online (||J_hat||_F, ||dJ_hat/dq||_F) (used with
    ``true_norms``); ``ctl``, ``bnd``, ``m`` the Tsm, Bounds and Model records.
    Returns (v, w, s): the torque, the integrand w = lambda0 sig(e)^alpha1 + lambda1 sig(ed)^alpha2
    and the sliding variable s.
    """
    q, qd, e, ed = seen
    # s = e-dot + int (lambda0 sig(e)^alpha1 + lambda1 sig(e-dot)^alpha2), Eq. (3.10)
    w = (_integrand(e[0], ed[0], ctl), _integrand(e[1], ed[1], ctl), _integrand(e[2], ed[2], ctl))
    V = math.sqrt((w[0] - pdd[0]) ** 2 + (w[1] - pdd[1]) ** 2 + (w[2] - pdd[2]) ** 2)
    s = (ed[0] + integral[0], ed[1] + integral[1], ed[2] + integral[2])
    E = bound_E(q, qd, m.q_init, bnd)
    if ctl.true_norms:
        nJ, ndJ = norms
    else:
        nJ, ndJ = jacobian_norm_bounds(q, m.objective.q_rest, bnd, ctl.with_objective)
    W = bound_W(nJ, ndJ, bnd.Lambda_max, E, qd)
    gain = ctl.c / bnd.a * (V + W + ctl.c_prime)
    scale = switching_scale(math.sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]), gain, ctl)
    # v = J_hat^T u, Eq. (3.13)
    v = (scale * _column_dot(J_hat, s, 0), scale * _column_dot(J_hat, s, 1), scale * _column_dot(J_hat, s, 2))
    return v, w, s


@kernel
def tsm_controller(trig, seen, pdd, integral, m, bnd, ctl, dJ_hat):
    """The TSM controller at one instant: J_hat from the estimated lengths X_hat, then ``tsm_law``.

    J_hat is the extended Jacobian of (2.10) at the seen q with X_hat (Section 3: the controller
    knows X only through its estimate); ``trig`` holds the link-angle cosines and sines of the seen
    q; ``dJ_hat`` is a (3, 3, 3) scratch for ||dJ_hat/dq||_F with ``true_norms``.
    Returns (v, w, s) of ``tsm_law``, Eqs (3.10)-(3.13).
    """
    nt = 3 if ctl.with_objective else 2
    _, J_hat = extended_kinematics(trig, seen.q, m.X_hat, m.objective, ctl.with_objective)
    norms = (0.0, 0.0)
    if ctl.true_norms:
        extended_jacobian_dq_into(tail_sums(trig, m.X_hat), seen.q, m.objective, ctl.with_objective, dJ_hat)
        nJ = 0.0
        for i in range(nt):
            for k in range(3):
                nJ += J_hat[i][k] * J_hat[i][k]
        norms = (math.sqrt(nJ), frobenius_rows(dJ_hat, nt))
    return tsm_law(seen, pdd, integral, J_hat, norms, ctl, bnd, m)


@kernel
def step(trig, seen, pt, state, m, bnd, ctl, scratch):
    """The TSM law as the loop calls every controller (``sim.loop``), Eqs (3.10)-(3.13).

    ``pt`` = (p_d, p_d', p_d''), ``state`` the integral term of s (3.10), ``ctl`` the Tsm record, ``scratch``
    the (3, 3, 3) array of ``tsm_controller``. Returns (v, the integrand w = d/dt of the state, e_hat = the e it
    saw, s).
    """
    v, w, s = tsm_controller(trig, seen, (pt[2][0], pt[2][1], 0.0), state, m, bnd, ctl, scratch)
    return v, w, seen.e, s
