"""Fixed-step closed loop of a controller on a serial chain of n joints (the generic core; compiled).

The loop of ``sim.loop`` on arrays over n, for the TSM law (``control.tsm_serial``), the baseline (4.5) and the
task-space baselines (each controller's declared ``serial_law``), one compiled entry per controller with its step
inlined (``serial_loop_for``), with the options of ``sim.loop``: measurement noise, the Levant differentiators and
the ``hardware`` effects, all run-time data of one compiled entry. Per control step k (t_k = k * control period):

1. the task-space sensor: e = f(q, X) - (p_d, 0), e-dot = J(q, X) qd - (p_d', 0) and the task's desired
   acceleration, of the extended task of the run's task space (``model.extended.task_error``: m task rows, the
   spatial pose's orientation error e_o; with the objective, so that e^a is recorded also when the controller
   tracks e^e only), with the true chain (for a controller without the sensor, (4.5), on recording steps only);
   the readings q + eta_q(t_k) and e + eta_e(t_k) (its first nt components), quantised by the encoder and the task
   sensor (``hardware``), as ``sim.loop.measure`` and ``sim.loop.quantize``;
2. the differentiators (3.27)-(3.28) from t_(k-1) to t_k with L = Lambda_max (||v|| + E) of step k-1 and their
   discretisation (``control.differentiator.differentiator1`` per channel), as ``sim.loop``; what the controller
   sees: the readings or the estimates y0, z0, and the true or the estimated velocities;
3. the controller's step on what it sees (for the TSM: J_hat of the chain with X_hat, the law (3.10)-(3.13),
   (3.23), (3.25)-(3.26); the integral of (3.10) by forward Euler over the control period); the commanded torque
   delayed by ``hardware.delay`` periods and saturated at the torque limit: the applied v;
4. the sample at t_k (on recording steps) and the running integrals of ||v||, ||v||^2 and the total
   variation of the applied v at the control rate, as ``sim.loop``;
5. the plant (2.1) with the friction (2.3) over the control period by ``substeps`` RK4 steps of
   ``model.serial.rk4_step``, v held.

Every array is allocated by the caller (``sim.serial_run``): the loop allocates nothing, and it is compiled
without reference counting (``model.jit.borrowing_entry``).
"""

from __future__ import annotations

import math
from collections import namedtuple

from ..control.differentiator import differentiator1
from ..control.redundancy_serial import extended
from ..control.tsm_serial import bound_E
from ..model.extended import task_error
from ..model.jit import borrowing_entry, entry, kernel
from ..model.records import NONFINITE, OK, RUNAWAY
from ..model.serial import friction, rk4_step
from ..model.trajectories import desired_task
from .loop import _quantum

# The constants of one run.
SerialRun = namedtuple(
    "SerialRun",
    [
        "chain",  # model.chain.Chain: the true arm (kinematics X and dynamics)
        "chain_hat",  # Chain of the controller's kinematics: X_hat (the X of (4.5) with kinematics: exact); read
        #               for its kinematics only
        "objective",  # model.extended.TaskObjective: the task space and its m, q_rest, c_A K_A, normalized
        "d",  # (5, n) friction constants of (2.3) per joint
        "q_init",  # (n,) q(0) [rad]
        "qd_init",  # (n,) qd(0) [rad/s]
        "traj_kind",  # int, model.trajectories
        "traj_params",  # (trajectories.N_PARAMS,) tuple
        "bounds",  # model.records.Bounds
        "ctl",  # the controller's parameter record (its declaration's ``record``)
        "nt",  # int: the task dimension of the e the controller sees (and of e_hat, its state): n (TSM with A) or m
        "n_steps", "substeps", "h", "record_every", "max_speed",  # the time grid and the runaway guard
        # the options of sim.loop (all off: the exact sensor, velocities and actuator)
        "chain_m",  # Chain of the model-based controllers' M_hat, C_hat, G_hat (the true arm: Y_hat null)
        "ns",  # int: the components of the s the controller shows (n for the r of (4.5))
        "task_sensor",  # bool: the controller reads the task-space sensor (Needs.task_sensor)
        "diff",  # model.records.Diff: the differentiators (3.27)-(3.28)
        "hardware",  # model.records.Hardware, its ``limit`` an (n,) array
        "noisy",  # bool: measurement noise eta_q, eta_e (sim.noise)
        "eta_q",  # (n_steps + 1, n) eta_q(t_k) [rad] ((1, n) without noise)
        "eta_e",  # (n_steps + 1, nt) eta_e(t_k) ((1, nt) without noise)
    ],
)

# The workspace: the chains' ChainData and TaskData and the loop's vectors. q, qd, e, ed are what the controller
# sees; x, xd the plant's state; v the commanded torque, v_app the applied one.
SerialWork = namedtuple(
    "SerialWork",
    ["data", "task", "data_hat", "task_hat", "q", "qd", "v", "v_prev", "e", "ed", "pdd", "integral", "w", "s",
     "u", "a",  # u, a: the baselines' work vectors
     "x", "xd", "e_true", "ed_true", "qm", "em", "q_prev", "e_prev", "y0", "y1", "z0", "z1", "v_app",
     "pending"],  # (max(delay, 1), n): the commands waiting for their delay
)

# The recording buffers, one row per sample: t, q, qd, v (n), e (n: e^e, e^a), e_hat (nt), s (ns), A, v_peak,
# cum (3), v_cmd (n).
SerialRecording = namedtuple("SerialRecording", ["t", "q", "qd", "v", "e", "e_hat", "s", "A", "v_peak", "cum",
                                                 "v_cmd"])


@kernel
def sense(chain, data, task, obj, q, qd, pt, e, ed, pdd):
    """Step 1: e = f(q, X) - (p_d, 0), e-dot = J qd - (p_d', 0) and the task's desired acceleration into e, ed, pdd
    (``model.extended.task_error``), Eq. (2.10)."""
    extended(chain, data, task, obj, q, True, False)  # e-dot needs no d e^a/dq as a matrix (model.extended)
    task_error(chain, data, task, obj, qd, pt, e, ed, pdd)


@kernel
def control_step(law, run, work, t):
    """Steps 1-3 at time t with the exact sensor, the controller seeing the state in work (q, qd, its state): e, ed,
    v, w and s into work (the oracle tests of the laws; the loop adds the options of steps 1-2).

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
def record(rec, i, t, work, run, peak, cum_v, cum_v2, cum_tv):
    """Step 4: row i of the recording buffers: the true state, the applied and the commanded torque, the true e, the
    e the controller used (its first nt components) and its s."""
    n = run.chain.n
    rec.t[i] = t
    for c in range(n):
        rec.q[i, c] = work.x[c]
        rec.qd[i, c] = work.xd[c]
        rec.v[i, c] = work.v_app[c]
        rec.e[i, c] = work.e_true[c]
        rec.v_cmd[i, c] = work.v[c]
    for c in range(run.nt):
        rec.e_hat[i, c] = work.e[c]
    for c in range(run.ns):
        rec.s[i, c] = work.s[c]
    rec.A[i] = objective_value(work.x, run.objective, n)
    rec.v_peak[i] = peak
    rec.cum[i, 0], rec.cum[i, 1], rec.cum[i, 2] = cum_v, cum_v2, cum_tv


@kernel
def measure(run, work, k, p):
    """Step 1: the readings q + eta_q(t_k) and e + eta_e(t_k) (its first nt components, 0 beyond) into work.qm,
    work.em, quantised: the encoder reads q, the task sensor the end-effector position e^e + p_d (e^a is passed
    unchanged), as ``sim.loop.measure`` and ``sim.loop.quantize``."""
    n, nt, hw = run.chain.n, run.nt, run.hardware
    for i in range(n):
        qi = work.x[i] + run.eta_q[k, i] if run.noisy else work.x[i]
        work.qm[i] = _quantum(qi, hw.q_res) if hw.q_res > 0.0 else qi
    for i in range(n):
        if i < nt:
            work.em[i] = work.e_true[i] + run.eta_e[k, i] if run.noisy else work.e_true[i]
        else:
            work.em[i] = 0.0
    if hw.p_res > 0.0:
        work.em[0] = _quantum(work.em[0] + p[0], hw.p_res) - p[0]
        work.em[1] = _quantum(work.em[1] + p[1], hw.p_res) - p[1]


@kernel
def differentiate(run, work, k, L, Tc):
    """Step 2: the differentiators (3.27)-(3.28) of q and e from t_(k-1) to t_k by their discretisation, with L;
    at k = 0 their start (y0 = q, z0 = e read, y1 = qd, z1 = e-dot true, or zero: ``differentiator.init``)."""
    n, nt, dif = run.chain.n, run.nt, run.diff
    if k == 0:
        for i in range(n):
            work.y0[i] = work.qm[i]
            work.y1[i] = 0.0 if dif.zero_init else work.xd[i]
        for i in range(nt):
            work.z0[i] = work.em[i]
            work.z1[i] = 0.0 if dif.zero_init else work.ed_true[i]
        return
    sqL = math.sqrt(L)
    for i in range(n):
        work.y0[i], work.y1[i] = differentiator1(dif.scheme, work.y0[i], work.y1[i], work.q_prev[i], work.qm[i], L,
                                                 sqL, dif.l0q, dif.l1q, Tc)
    if run.task_sensor:
        for i in range(nt):
            work.z0[i], work.z1[i] = differentiator1(dif.scheme, work.z0[i], work.z1[i], work.e_prev[i], work.em[i],
                                                     L, sqL, dif.l0e, dif.l1e, Tc)


@kernel
def seen(run, work):
    """Step 2: what the controller sees, into work.q, qd, e, ed: the readings, or the differentiators' estimates
    y0, z0 (``Diff.use_estimates``); their velocities y1, z1, or the true qd and e-dot (first nt components of e,
    0 beyond)."""
    n, nt, dif = run.chain.n, run.nt, run.diff
    est = dif.enabled and dif.use_estimates
    for i in range(n):
        work.q[i] = work.y0[i] if est else work.qm[i]
        work.qd[i] = work.y1[i] if dif.enabled else work.xd[i]
        if i < nt:
            work.e[i] = work.z0[i] if est else work.em[i]
            work.ed[i] = work.z1[i] if dif.enabled else work.ed_true[i]
        else:
            work.e[i] = work.ed[i] = 0.0


@kernel
def actuate(run, work, k):
    """Step 3: the torque applied from t_k into work.v_app: the command of t_(k-delay) (0 before t_delay),
    saturated per joint, as ``sim.loop.actuate``; ``work.pending`` is the ring buffer of the commands not
    applied yet (slot k mod delay holds the command of t_(k-delay) and receives that of t_k)."""
    n, hw = run.chain.n, run.hardware
    if hw.delay > 0:
        slot = k % hw.delay
        for i in range(n):
            work.v_app[i] = work.pending[slot, i] if k >= hw.delay else 0.0
            work.pending[slot, i] = work.v[i]
    else:
        for i in range(n):
            work.v_app[i] = work.v[i]
    if hw.limited:
        for i in range(n):
            work.v_app[i] = min(max(work.v_app[i], -hw.limit[i]), hw.limit[i])


@kernel
def plant_steps(chain, data, q, qd, v, h, substeps, fric):
    """Step 5: ``substeps`` RK4 steps of (2.1) with the friction (2.3) under the held v."""
    for _ in range(substeps):
        rk4_step(chain, data, q, qd, v, h, friction, fric)


@borrowing_entry
def sense_apart(chain, data, task, obj, q, qd, pt, e, ed, pdd):
    """``sense`` compiled on its own, for the loops of a spatial chain (``serial_loop_for``)."""
    sense(chain, data, task, obj, q, qd, pt, e, ed, pdd)


@borrowing_entry
def plant_apart(chain, data, q, qd, v, h, substeps, fric):
    """``plant_steps`` compiled on its own, for the loops of a spatial chain (``serial_loop_for``)."""
    plant_steps(chain, data, q, qd, v, h, substeps, fric)


_LOOPS: dict = {}


def serial_loop_for(step, apart: bool = False):
    """The compiled closed loop of a controller on the generic core: ``closed_loop`` with its ``step`` (its
    declaration's ``serial_law``) inlined, one cached entry per step, as ``sim.loop.loop_for``.

    ``apart``: the sensor and the plant are called, not inlined (``sense_apart``, ``plant_apart``: compiled once per
    chain and task type and shared by every controller's loop). For a spatial chain each of them costs about 2 us
    of work, and calling them costs no measurable time while the loop compiles in about half the time; for a planar
    chain, whose step is about 1 us, the calls would double it (benchmarks/bench_loop_apart.py).
    """
    key = (step, apart)
    if key not in _LOOPS:
        sense_step, plant_step = (sense_apart, plant_apart) if apart else (sense, plant_steps)

        def controller_loop(run, work, rec):
            return closed_loop(step, sense_step, plant_step, run, work, rec)

        _LOOPS[key] = borrowing_entry(controller_loop)
    return _LOOPS[key]


@kernel
def closed_loop(law, sense_step, plant_step, run, work, rec):
    """The closed loop of ``run`` (a SerialRun) on ``work`` (a SerialWork) under the controller step ``law``, steps
    1-5 of the module docstring, with the sensor ``sense_step`` (``sense``) and the plant ``plant_step``
    (``plant_steps``).

    Fills ``rec`` (a SerialRecording). Returns (status, samples recorded, stop time).
    """
    chain = run.chain
    n = chain.n
    nt = run.nt
    Tc = run.h * run.substeps
    dif, bnd = run.diff, run.bounds
    x, xd, v, v_app, v_prev, integral, w = work.x, work.xd, work.v, work.v_app, work.v_prev, work.integral, work.w
    for i in range(n):
        x[i], xd[i], v_prev[i], integral[i], work.pdd[i] = run.q_init[i], run.qd_init[i], 0.0, 0.0, 0.0
    fric = (run.d, run.q_init)
    cum_v = cum_v2 = cum_tv = peak = L = 0.0
    i_rec = until_record = 0
    status = OK
    t = 0.0
    for k in range(run.n_steps + 1):
        t = k * Tc
        recording = until_record == 0
        until_record = run.record_every - 1 if recording else until_record - 1
        pt = desired_task(run.traj_kind, run.traj_params, t)
        if run.task_sensor or recording:  # 1. (the baseline (4.5) computes its own e^e: the sensor only records)
            sense_step(chain, work.data, work.task, run.objective, x, xd, pt, work.e_true, work.ed_true, work.pdd)
        measure(run, work, k, pt[0])
        if dif.enabled:  # 2.
            differentiate(run, work, k, L, Tc)
            for i in range(n):
                work.q_prev[i], work.e_prev[i] = work.qm[i], work.em[i]
        seen(run, work)
        law(run, work, pt)  # 3.
        for i in range(nt):
            integral[i] += Tc * w[i]
        nc2 = 0.0
        for i in range(n):
            nc2 += v[i] * v[i]
        finite = math.isfinite(nc2)
        if dif.enabled and finite:  # the differentiators' L for the next step, from the command
            L = bnd.Lambda_max * (math.sqrt(nc2) + bound_E(work.q, work.qd, run.q_init, bnd, n))
        actuate(run, work, k)
        nv2 = 0.0
        dv2 = 0.0
        for i in range(n):
            nv2 += v_app[i] * v_app[i]
            dv2 += (v_app[i] - v_prev[i]) ** 2
        nv = math.sqrt(nv2)
        if k > 0:  # 4.
            cum_tv += math.sqrt(dv2)
        peak = peak if nv <= peak else nv
        if recording:
            record(rec, i_rec, t, work, run, peak, cum_v, cum_v2, cum_tv)
            i_rec += 1
            peak = 0.0
        if not finite:
            status = NONFINITE
            break
        cum_v += nv * Tc
        cum_v2 += nv2 * Tc
        for i in range(n):
            v_prev[i] = v_app[i]
        if k == run.n_steps:
            break
        plant_step(chain, work.data, x, xd, v_app, run.h, run.substeps, fric)  # 5.
        finite, fast = True, 0.0
        for i in range(n):
            finite = finite and math.isfinite(x[i]) and math.isfinite(xd[i])
            fast = max(fast, abs(xd[i]))
        if not finite or fast > run.max_speed:
            status = NONFINITE if not finite else RUNAWAY
            t = (k + 1) * Tc
            break
    return status, i_rec, t
