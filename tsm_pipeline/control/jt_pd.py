"""Approximate-Jacobian transpose control with gravity compensation, and a feed-forward for tracking.

The set-point law is that of C. C. Cheah, M. Hirano, S. Kawamura, S. Arimoto, "Approximate Jacobian
control for robots with uncertain kinematics and dynamics", IEEE Trans. Robotics and Automation
19(4), 692-702, 2003, with its adaptive gravity term replaced by the fixed estimate G_hat(q) and
the joint damping of C. C. Cheah, S. Kawamura, S. Arimoto, "Feedback control for robotic
manipulator with an uncertain Jacobian matrix", J. Robotic Systems 16(2), 119-134, 1999:

    v = -J_hat^T (K_p e + K_v e-dot) - K_q qd + G_hat(q) - P k_N grad A            (p_d constant)

with e = f_e(q, X) - p_d the measured task error (the TSM's task-space sensor), e-dot its rate,
J_hat = j(q, X_hat), P = I - J_hat# J_hat (``control.redundancy``) and A the objective of (2.9):
the last term is a posture torque in the null space of J_hat.

Tracking (our form; the papers above regulate): the desired motion is fed forward through the
estimated model at the current posture, as the minimum-norm joint motion that produces it,

    qd_d  = J_hat# pd_d,   qdd_d = J_hat# (pdd_d - J_hat-dot(q, qd_d) qd_d)
    v     = -J_hat^T (K_p e + K_v e-dot) - K_q (qd - qd_d) + M_hat(q) qdd_d + C_hat(q, qd_d) qd_d + G_hat(q)
            - P k_N grad A

The feed-forward depends on q and p_d only (not on measured velocities) and vanishes at a set point,
where the law is the one above. e-dot = J qd - pd_d already contains the desired velocity.
"""

from __future__ import annotations

from ..model.extended import desired_twist, error_transposed
from ..model.jit import kernel
from ..model.kinematics import tail_sums
from ..model.serial import forward_kinematics, frame_bias_acceleration, frame_jacobian
from ..model.vec3 import ZERO3
from .redundancy import (
    jacobian_rate_times,
    model_torque,
    null_project,
    objective_gradient,
    pinv_times,
    pseudo_inverse,
    transpose_times,
)
from .redundancy_serial import model_torque_into, null_project_into, pinv_solve, shown_rate, task_rows, transpose_into


@kernel
def jt_pd_law(q, qd, e, ed, pt, tails, gains, obj):
    """Torque v of the approximate-Jacobian transpose law with feed-forward (module docstring), 3-tuple in N m.

    J_hat is the Jacobian of f_e (2.5) with X_hat, grad A that of the objective (2.9), and M_hat,
    C_hat, G_hat are (4.2), the Christoffel C and (4.4) in Y_hat.

    ``q``, ``qd`` are the seen joint positions and velocities, ``e``, ``ed`` the seen task error and
    its rate (their first two components, e^e), ``pt`` = (p_d, p_d', p_d''), ``tails`` the tail
    sums of X_hat at q, ``gains`` the JtPd record and ``obj`` the Objective record of A.
    """
    _, ped, pedd = pt
    pinv = pseudo_inverse(tails, gains.mu2)
    # minimum-norm desired joint motion of the estimated arm at q
    qd_d = pinv_times(pinv, ped)
    Jdq = jacobian_rate_times(tails, qd_d, qd_d)
    qdd_d = pinv_times(pinv, (pedd[0] - Jdq[0], pedd[1] - Jdq[1]))
    ff = model_torque(q, qd_d, qd_d, qdd_d, gains.Y_hat)  # M_hat qdd_d + C_hat(q, qd_d) qd_d + G_hat
    fb = transpose_times(pinv, (gains.Kp * e[0] + gains.Kv * ed[0], gains.Kp * e[1] + gains.Kv * ed[1]))
    gA = objective_gradient(q, obj)
    n = null_project(pinv, (gains.k_null * gA[0], gains.k_null * gA[1], gains.k_null * gA[2]))
    return (
        ff[0] - fb[0] - gains.Kq * (qd[0] - qd_d[0]) - n[0],
        ff[1] - fb[1] - gains.Kq * (qd[1] - qd_d[1]) - n[1],
        ff[2] - fb[2] - gains.Kq * (qd[2] - qd_d[2]) - n[2],
    )


@kernel
def jt_pd_controller(trig, seen, pt, m, gains):
    """The jt_pd controller at one instant: tail sums of X_hat at the seen q, then ``jt_pd_law``.

    ``trig`` holds the link-angle cosines and sines of the seen q, ``seen`` is what the controller
    sees (``control.tsm.Seen``), ``pt`` = (p_d, p_d', p_d''), ``m`` the Model record, ``gains`` the
    JtPd record.
    """
    return jt_pd_law(seen.q, seen.qd, seen.e, seen.ed, pt, tail_sums(trig, m.X_hat), gains, m.objective)


@kernel
def step(trig, seen, pt, state, m, bnd, gains, scratch):
    """The jt_pd law as the loop calls every controller (``sim.loop``); ``gains`` the JtPd record.

    No internal state. Returns (v, 0, the e^e and the e^e-dot it used, to record as e_hat and s).
    """
    return jt_pd_controller(trig, seen, pt, m, gains), ZERO3, seen.e, seen.ed


@kernel
def serial_law(chain_hat, data_hat, task_hat, chain_m, data_m, q, qd, e, ed, pt, gains, obj, n, v, u, a):
    """Torque v of the approximate-Jacobian transpose law with feed-forward over n joints on the generic core (module
    docstring; ``control.redundancy_serial`` for J_hat, J_hat# and the model terms; ``jt_pd_law``) for a task of m
    rows (``obj.m``). ``pt`` = ``model.trajectories.desired_task``, ``gains`` the JtPd record (Y_hat not read).

    The feed-forward is the minimum-norm joint motion of the desired twist of the task rows (p_d', and phi_d' or
    omega_d) through the kinematic rows j_hat; the feedback J_e_hat^T (K_p e + K_v e-dot) transposes the Jacobian of
    the error, de/dq = j_hat for a position or the planar pose, with E_hat^T on the spatial pose's orientation rows
    (``model.orientation``: de_o/dq = E J_omega); P = I - j_hat# j_hat projects the objective's gradient.
    """
    forward_kinematics(chain_hat, data_hat, q)
    frame_jacobian(chain_hat, data_hat)
    m = len(obj.rows)
    task_rows(data_hat, task_hat, obj, n)
    J, y = task_hat.J, task_hat.y
    for i in range(m):
        y[i] = desired_twist(obj, pt, i)[0]
    pinv_solve(J, gains.mu2, task_hat, m, n)
    transpose_into(J, y, u, m, n)  # qd_d = J_hat# pd_d
    frame_bias_acceleration(chain_hat, data_hat, u)  # J_hat-dot(q, qd_d) qd_d
    for i in range(m):
        y[i] = desired_twist(obj, pt, i)[1] - data_hat.a_ee[obj.rows[i]]
    pinv_solve(J, gains.mu2, task_hat, m, n)
    transpose_into(J, y, a, m, n)  # qdd_d
    model_torque_into(chain_m, data_m, q, u, a, v, n)  # v holds the feed-forward for now
    b = task_hat.b
    for i in range(m):
        b[i] = gains.Kp * e[i] + gains.Kv * ed[i]
    error_transposed(data_hat, obj, pt[3], b)  # J_e^T b = j^T (E^T b) on the spatial pose's orientation rows
    for k in range(n):
        acc = J[0, k] * b[0]
        for i in range(1, m):
            acc += J[i, k] * b[i]
        v[k] -= acc + gains.Kq * (qd[k] - u[k])
        a[k] = gains.k_null * obj.cK[k] * (q[k] - obj.q_rest[k])  # k_N grad A
    null_project_into(J, gains.mu2, a, u, task_hat, m, n)
    for k in range(n):
        v[k] -= u[k]


@kernel
def serial_step(run, work, pt):
    """The jt_pd law as the generic loop calls every controller (``sim.serial_loop``): v into ``work``."""
    serial_law(run.chain_hat, work.data_hat, work.task_hat, run.chain_m, work.data, work.q, work.qd, work.e, work.ed,
               pt, run.ctl, run.objective, run.chain.n, work.v, work.u, work.a)
    shown_rate(work, len(run.objective.rows))
