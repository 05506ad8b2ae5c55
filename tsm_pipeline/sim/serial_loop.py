"""Fixed-step closed loop of a controller on a serial chain of n joints (the generic core; compiled).

The loop of ``sim.loop`` on arrays over n, for the TSM law (``control.tsm_serial``) and the task-space
baselines (each controller's declared ``serial_law``), one compiled entry per controller with its step inlined
(``serial_loop_for``), in the part that the generic core covers so far: exact velocities, no measurement noise,
no differentiators and no ``hardware`` effects. Per control step k (t_k = k * control period), for the TSM law
(a baseline reads e^e and e^e-dot of step 1 and computes its torque in step 3):

1. the task-space sensor: e = f(q, X) - (p_d, 0) and e-dot = J(q, X) qd - (p_d', 0) of the extended task of the
   run's task space (``model.extended.task_error``: m task rows, the spatial pose's orientation error e_o; with the
   objective, so that e^a is recorded also when the controller tracks e^e only), with the true chain, and the
   task's desired acceleration;
2. J_hat, the extended Jacobian of the chain with the estimated link lengths X_hat at the same q (and, with
   ``norms: true_norms``, ||J_hat||_F and ||dJ_hat/dq||_F);
3. the TSM law (``tsm_serial_law``), Eqs (3.10)-(3.13), (3.23), (3.25)-(3.26); the integral of (3.10) by
   forward Euler over the control period;
4. the sample at t_k (on recording steps) and the running integrals of ||v||, ||v||^2 and the total
   variation of v at the control rate, as ``sim.loop``;
5. the plant (2.1) with the friction (2.3) over the control period by ``substeps`` RK4 steps of
   ``model.serial.rk4_step``, v held.

Every array is allocated by the caller (``sim.serial_run``): the loop allocates nothing, and it is compiled
without reference counting (``model.jit.borrowing_entry``).
"""

from __future__ import annotations

import math
from collections import namedtuple

from ..control.redundancy_serial import extended
from ..model.extended import task_error
from ..model.jit import borrowing_entry, entry, kernel
from ..model.records import NONFINITE, OK, RUNAWAY
from ..model.serial import friction, rk4_step
from ..model.trajectories import desired_task

# The constants of one run.
SerialRun = namedtuple(
    "SerialRun",
    [
        "chain",  # model.chain.Chain: the true arm (kinematics X and dynamics)
        "chain_hat",  # Chain with the estimated link lengths X_hat (its kinematics only are read)
        "objective",  # model.extended.TaskObjective: the task space and its m, q_rest, c_A K_A, normalized
        "d",  # (5, n) friction constants of (2.3) per joint
        "q_init",  # (n,) q(0) [rad]
        "qd_init",  # (n,) qd(0) [rad/s]
        "traj_kind",  # int, model.trajectories
        "traj_params",  # (trajectories.N_PARAMS,) tuple
        "bounds",  # model.records.Bounds
        "ctl",  # the controller's parameter record (its declaration's ``record``)
        "nt",  # int: the task dimension the controller uses (its s and state): n (TSM with A) or m
        "n_steps", "substeps", "h", "record_every", "max_speed",  # the time grid and the runaway guard
    ],
)

# The workspace: the chains' ChainData and TaskData and the loop's vectors.
SerialWork = namedtuple(
    "SerialWork",
    ["data", "task", "data_hat", "task_hat", "q", "qd", "v", "v_prev", "e", "ed", "pdd", "integral", "w", "s",
     "u", "a"],  # u, a: the baselines' work vectors
)

# The recording buffers, one row per sample: t, q, qd, v (n), e (n: e^e, e^a), s (nt), A, v_peak, cum (3).
SerialRecording = namedtuple("SerialRecording", ["t", "q", "qd", "v", "e", "s", "A", "v_peak", "cum"])


@kernel
def sense(chain, data, task, obj, q, qd, pt, e, ed, pdd):
    """Step 1: e = f(q, X) - (p_d, 0), e-dot = J qd - (p_d', 0) and the task's desired acceleration into e, ed, pdd
    (``model.extended.task_error``), Eq. (2.10)."""
    extended(chain, data, task, obj, q, True)
    task_error(chain, data, task, obj, qd, pt, e, ed, pdd)


@kernel
def control_step(law, run, work, t):
    """Steps 1-3 at time t and the state in work (q, qd, the controller's state): v, w and s into work.

    Returns ``desired_task`` at t.
    """
    pt = desired_task(run.traj_kind, run.traj_params, t)
    sense(run.chain, work.data, work.task, run.objective, work.q, work.qd, pt, work.e, work.ed, work.pdd)
    law(run, work, pt)
    return pt


@entry
def control_step_into(step, run, work, t):
    """``control_step`` of a controller's ``step`` for Python (the oracle tests of the laws)."""
    control_step(step, run, work, t)


@kernel
def objective_value(q, obj, n):
    """A(q) = c_A/2 <q - q_rest, K_A (q - q_rest)>, Eq. (2.9), K_A diagonal."""
    acc = 0.0
    for i in range(n):
        acc += 0.5 * obj.cK[i] * (q[i] - obj.q_rest[i]) ** 2
    return acc


@kernel
def record(rec, i, t, work, nt, n, peak, cum_v, cum_v2, cum_tv, obj):
    """Step 4: row i of the recording buffers."""
    rec.t[i] = t
    for c in range(n):
        rec.q[i, c] = work.q[c]
        rec.qd[i, c] = work.qd[c]
        rec.v[i, c] = work.v[c]
        rec.e[i, c] = work.e[c]
    for c in range(nt):
        rec.s[i, c] = work.s[c]
    rec.A[i] = objective_value(work.q, obj, n)
    rec.v_peak[i] = peak
    rec.cum[i, 0], rec.cum[i, 1], rec.cum[i, 2] = cum_v, cum_v2, cum_tv


@kernel
def plant_steps(chain, data, q, qd, v, h, substeps, fric):
    """Step 5: ``substeps`` RK4 steps of (2.1) with the friction (2.3) under the held v."""
    for _ in range(substeps):
        rk4_step(chain, data, q, qd, v, h, friction, fric)


_LOOPS: dict = {}


def serial_loop_for(step):
    """The compiled closed loop of a controller on the generic core: ``closed_loop`` with its ``step`` (its
    declaration's ``serial_law``) inlined, one cached entry per step, as ``sim.loop.loop_for``."""
    if step not in _LOOPS:

        def controller_loop(run, work, rec):
            return closed_loop(step, run, work, rec)

        _LOOPS[step] = borrowing_entry(controller_loop)
    return _LOOPS[step]


@kernel
def closed_loop(law, run, work, rec):
    """The closed loop of ``run`` (a SerialRun) on ``work`` (a SerialWork) under the controller step ``law``, steps
    1-5 of the module docstring.

    Fills ``rec`` (a SerialRecording). Returns (status, samples recorded, stop time).
    """
    chain = run.chain
    n = chain.n
    nt = run.nt
    Tc = run.h * run.substeps
    q, qd, v, v_prev, integral, w = work.q, work.qd, work.v, work.v_prev, work.integral, work.w
    for i in range(n):
        q[i], qd[i], v_prev[i], integral[i], work.pdd[i] = run.q_init[i], run.qd_init[i], 0.0, 0.0, 0.0
    fric = (run.d, run.q_init)
    cum_v = cum_v2 = cum_tv = peak = 0.0
    i_rec = until_record = 0
    status = OK
    t = 0.0
    for k in range(run.n_steps + 1):
        t = k * Tc
        recording = until_record == 0
        until_record = run.record_every - 1 if recording else until_record - 1
        control_step(law, run, work, t)  # 1.-3.
        for i in range(nt):
            integral[i] += Tc * w[i]
        nv2 = 0.0
        dv2 = 0.0
        for i in range(n):
            nv2 += v[i] * v[i]
            dv2 += (v[i] - v_prev[i]) ** 2
        finite = math.isfinite(nv2)
        nv = math.sqrt(nv2)
        if k > 0:  # 4.
            cum_tv += math.sqrt(dv2)
        peak = peak if nv <= peak else nv
        if recording:
            record(rec, i_rec, t, work, nt, n, peak, cum_v, cum_v2, cum_tv, run.objective)
            i_rec += 1
            peak = 0.0
        if not finite:
            status = NONFINITE
            break
        cum_v += nv * Tc
        cum_v2 += nv2 * Tc
        for i in range(n):
            v_prev[i] = v[i]
        if k == run.n_steps:
            break
        plant_steps(chain, work.data, q, qd, v, run.h, run.substeps, fric)  # 5.
        finite, fast = True, 0.0
        for i in range(n):
            finite = finite and math.isfinite(q[i]) and math.isfinite(qd[i])
            fast = max(fast, abs(qd[i]))
        if not finite or fast > run.max_speed:
            status = NONFINITE if not finite else RUNAWAY
            t = (k + 1) * Tc
            break
    return status, i_rec, t
