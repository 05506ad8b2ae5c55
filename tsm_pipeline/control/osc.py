"""Operational-space control: the simplified acceleration-based law with a null-space term.

J. Nakanishi, R. Cory, M. Mistry, J. Peters, S. Schaal, "Operational space control: a theoretical
and empirical comparison", Int. J. Robotics Research 27(6), 737-757, 2008: the "simplified
acceleration-based" controller (a task-space computed torque whose joint acceleration resolves the
redundancy with a pseudo-inverse), written with the estimated model the TSM controller gets:

    xdd_r  = pdd_d + K_d (pd_d - xd) + K_p (p_d - x)   = pdd_d - K_d e-dot - K_p e
    qdd_r  = J_hat# (xdd_r - J_hat-dot qd) + (I - J_hat# J_hat) xi,   xi = -K_dn qd - k_A grad A
    v      = M_hat(q) qdd_r + C_hat(q, qd) qd + G_hat(q)                    (null_space: acceleration)

or, with the null-space term added at the torque level and not through M_hat,

    v      = M_hat(q) J_hat# (xdd_r - J_hat-dot qd) + C_hat(q, qd) qd + G_hat(q) + (I - J_hat# J_hat) xi
                                                                            (null_space: torque)

with e = f_e(q, X) - p_d the measured task error (the TSM's task-space sensor), e-dot its rate,
J_hat = j(q, X_hat), J_hat# exact or damped (``control.redundancy``), M_hat, C_hat, G_hat from Y_hat
(Eqs 4.2-4.4), A the objective of (2.9) and K_p, K_d, K_dn, k_A scalars (isotropic gains).
(I - J_hat# J_hat)^T = I - J_hat# J_hat, so the torque-level term is projected by the same P; it is
not dynamically consistent (J M^-1 P xi != 0) and disturbs the task, the price of skipping M_hat.
With X_hat = X, Y_hat = Y, no friction and the exact pseudo-inverse, the acceleration-level law is an
exact computed torque: e-ddot + K_d e-dot + K_p e = 0 (up to the zero-order hold).
"""

from __future__ import annotations

from ..model.jit import kernel
from ..model.kinematics import tail_sums
from ..model.vec3 import ZERO3
from .redundancy import jacobian_rate_times, model_torque, null_project, objective_gradient, pinv_times, pseudo_inverse
from .redundancy_serial import (
    error_rows,
    estimated_jacobian,
    model_torque_into,
    null_project_into,
    pinv_solve,
    shown_rate,
    transpose_into,
)


@kernel
def osc_law(q, qd, e, ed, pdd, tails, gains, obj):
    """Torque v of the operational-space law (module docstring; Nakanishi et al. 2008), 3-tuple in N m.

    J_hat is the Jacobian of f_e (2.5) with X_hat, grad A that of the objective (2.9), and M_hat,
    C_hat, G_hat are (4.2), the Christoffel C and (4.4) in Y_hat.

    ``q``, ``qd`` are the seen joint positions and velocities, ``e``, ``ed`` the seen task error and
    its rate (their first two components, e^e), ``pdd`` = p_d'' (2-tuple), ``tails`` the tail sums
    of X_hat at q, ``gains`` the Osc record and ``obj`` the Objective record of A.
    """
    pinv = pseudo_inverse(tails, gains.mu2)
    Jdq = jacobian_rate_times(tails, qd, qd)
    # xdd_r - J_hat-dot qd, with xdd_r = p_d'' - K_d e-dot - K_p e
    b = (pdd[0] - gains.Kd * ed[0] - gains.Kp * e[0] - Jdq[0], pdd[1] - gains.Kd * ed[1] - gains.Kp * e[1] - Jdq[1])
    a_task = pinv_times(pinv, b)
    gA = objective_gradient(q, obj)
    n = null_project(pinv, (-gains.Kdn * qd[0] - gains.kA * gA[0], -gains.Kdn * qd[1] - gains.kA * gA[1],
                            -gains.Kdn * qd[2] - gains.kA * gA[2]))
    if gains.torque_null:
        v = model_torque(q, qd, qd, a_task, gains.Y_hat)
        return v[0] + n[0], v[1] + n[1], v[2] + n[2]
    return model_torque(q, qd, qd, (a_task[0] + n[0], a_task[1] + n[1], a_task[2] + n[2]), gains.Y_hat)


@kernel
def osc_controller(trig, seen, pdd, m, gains):
    """The osc controller at one instant: tail sums of X_hat at the seen q, then ``osc_law``.

    ``trig`` holds the link-angle cosines and sines of the seen q, ``seen`` is what the controller
    sees (``control.tsm.Seen``), ``pdd`` = p_d'', ``m`` the Model record, ``gains`` the Osc record.
    """
    return osc_law(seen.q, seen.qd, seen.e, seen.ed, pdd, tail_sums(trig, m.X_hat), gains, m.objective)


@kernel
def step(trig, seen, pt, state, m, bnd, gains, scratch):
    """The osc law as the loop calls every controller (``sim.loop``); ``gains`` the Osc record.

    No internal state. Returns (v, 0, the e^e and the e^e-dot it used, to record as e_hat and s).
    """
    return osc_controller(trig, seen, pt[2], m, gains), ZERO3, seen.e, seen.ed


@kernel
def serial_law(chain_hat, data_hat, task_hat, chain_m, data_m, q, qd, e, ed, pdd, R_d, gains, obj, n, v, u, a):
    """Torque v of the operational-space law over n joints on the generic core (module docstring; ``osc_law``) for a
    task of m rows (``obj.m``): J_hat = de/dq of the chain with X_hat and its J_hat-dot qd
    (``control.redundancy_serial.error_rows``), M_hat qdd_r + C_hat qd + G_hat by the RNEA of ``chain_m``.

    ``e``, ``ed`` the seen task error and its rate (e^e: the first m components), ``pdd`` the task's desired
    acceleration (p_d''; for an orientation the a_d of ``model.orientation``), ``R_d`` the desired rotation,
    ``gains`` the Osc record (its Y_hat is not read: ``chain_m`` is the model), ``obj`` the TaskObjective of A.
    """
    estimated_jacobian(chain_hat, data_hat, q, qd)
    m = len(obj.rows)
    error_rows(data_hat, task_hat, obj, R_d, n)
    J, y = task_hat.J, task_hat.y
    for i in range(m):  # xdd_r - J_hat-dot qd
        y[i] = pdd[i] - gains.Kd * ed[i] - gains.Kp * e[i] - task_hat.b[i]
    pinv_solve(J, gains.mu2, task_hat, m, n)
    transpose_into(J, y, a, m, n)  # the task part J_hat# (xdd_r - J_hat-dot qd)
    for k in range(n):  # xi = -K_dn qd - k_A grad A, grad A = c_A K_A (q - q_rest) of (2.9)
        u[k] = -gains.Kdn * qd[k] - gains.kA * obj.cK[k] * (q[k] - obj.q_rest[k])
    null_project_into(J, gains.mu2, u, v, task_hat, m, n)  # v holds P xi for now
    if gains.torque_null:
        for k in range(n):
            u[k] = v[k]
        model_torque_into(chain_m, data_m, q, qd, a, v, n)
        for k in range(n):
            v[k] += u[k]
        return
    for k in range(n):
        a[k] += v[k]
    model_torque_into(chain_m, data_m, q, qd, a, v, n)


@kernel
def serial_step(run, work, pt):
    """The osc law as the generic loop calls every controller (``sim.serial_loop``): v into ``work``."""
    serial_law(run.chain_hat, work.data_hat, work.task_hat, run.chain_m, work.data, work.q, work.qd, work.e, work.ed,
               work.pdd, pt[3], run.ctl, run.objective, run.chain.n, work.v, work.u, work.a)
    shown_rate(work, len(run.objective.rows))
