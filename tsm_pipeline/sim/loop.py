"""Fixed-step closed-loop simulator: zero-order-hold control, RK4 plant, decimated recording.

Per control step k (t_k = k * control_period):

1. the sensors read q (+ noise eta_q) and the task error e = f(q, X) - p_d (+ noise eta_e), with the
   TRUE kinematics X (docs/interpretation.md: task-space sensor), quantised by the encoder and the task sensor
   (``hardware``);
2. the differentiators advance from t_(k-1) to t_k with L = Lambda_max (||v|| + E) of step k-1
   (docs/interpretation.md), by their discretisation: explicit Euler (default) and the eigenvalue scheme from the
   sample at t_(k-1), the (semi-)implicit schemes from the one at t_k (``differentiator_step``);
3. the controller computes v from what it sees: exact velocities, or the Levant estimates;
   The commanded torque is delayed by ``hardware.delay`` periods and saturated at the torque limit:
   the applied v;
4. the sample at t_k is recorded (on recording steps), also when v is not finite;
5. the plant is integrated over the control period with ``substeps`` RK4 steps, the applied v held.

Running integrals of ||v|| and ||v||^2 and the total variation of the applied v are accumulated at the
control rate, so the torque metrics are exact for the zero-order-hold torque, not estimates from samples.
The loop stops with a status instead of raising on a non-finite state or a runaway joint speed.

The hot path is scalar code on tuples: the state is carried in local tuples, the parameter
records hold tuples, and the only arrays are the recording buffers and the noise paths. One set of
link-angle sines and cosines per step serves the true and the estimated kinematics when the
controller sees the true q.
"""

from __future__ import annotations

import math

import numpy as np

from ..control.differentiator import differentiator_step
from ..control.tsm import Seen
from ..model.bounds import bound_E
from ..model.dynamics import rk4_step
from ..model.jit import entry, kernel, leaf, uncached_entry
from ..model.kinematics import extended_kinematics, link_trig, objective_value
from ..model.records import NONFINITE, OK, RUNAWAY
from ..model.trajectories import desired_motion
from ..model.vec3 import ZERO3, axpy3, dist3


@leaf
def _task(x, nt):
    """The first nt components of a task vector, padded with 0 (no e^a without the objective)."""
    return x[0], x[1], (x[2] if nt == 3 else 0.0)


@kernel
def task_error(trig, q, qd, pt, m):
    """Step 1: the true task error e = f(q, X) - (p_d, 0) and its rate J qd - (p_d', 0), Eq. (2.10)."""
    f, J = extended_kinematics(trig, q, m.X, m.objective, True)
    p, pd, _ = pt
    e = (f[0] - p[0], f[1] - p[1], f[2])
    ed = (
        J[0][0] * qd[0] + J[0][1] * qd[1] + J[0][2] * qd[2] - pd[0],
        J[1][0] * qd[0] + J[1][1] * qd[1] + J[1][2] * qd[2] - pd[1],
        J[2][0] * qd[0] + J[2][1] * qd[1] + J[2][2] * qd[2],
    )
    return e, ed


@kernel
def measure(q, e, noise, k, noisy, nt):
    """Step 1: the readings q + eta_q(t_k) and e + eta_e(t_k) (its first nt components), docs/interpretation.md."""
    if not noisy:
        return q, _task(e, nt)
    eq, ee = noise.eta_q, noise.eta_e
    return ((q[0] + eq[k, 0], q[1] + eq[k, 1], q[2] + eq[k, 2]),
            (e[0] + ee[k, 0], e[1] + ee[k, 1], (e[2] + ee[k, 2]) if nt == 3 else 0.0))


@leaf
def _quantum(x, res):
    """x read by a sensor of resolution res: the nearest multiple of res (res = 0: x itself)."""
    return res * math.floor(x / res + 0.5) if res > 0.0 else x


@kernel
def quantize(q, e, pt, hw):
    """Step 1: the encoder reading of q and the task sensor's e^e = read position - p_d (``hardware``).

    The task sensor reads the end-effector position p = e^e + p_d; e^a (third component) is not a
    sensor reading and is passed unchanged.
    """
    if hw.q_res > 0.0:
        q = (_quantum(q[0], hw.q_res), _quantum(q[1], hw.q_res), _quantum(q[2], hw.q_res))
    if hw.p_res > 0.0:
        p = pt[0]
        e = (_quantum(e[0] + p[0], hw.p_res) - p[0], _quantum(e[1] + p[1], hw.p_res) - p[1], e[2])
    return q, e


@kernel
def actuate(v_cmd, k, hw, pending):
    """Step 3: the torque applied from t_k: the command of t_(k-delay) (0 before t_delay), saturated per joint.

    ``pending`` is a (delay, 3) ring buffer of the commands not applied yet; slot k mod delay holds
    the command of t_(k-delay) and receives that of t_k.
    """
    v = v_cmd
    if hw.delay > 0:
        slot = k % hw.delay
        v = (pending[slot, 0], pending[slot, 1], pending[slot, 2]) if k >= hw.delay else ZERO3
        pending[slot, 0], pending[slot, 1], pending[slot, 2] = v_cmd
    if hw.limited:
        lim = hw.limit
        v = (min(max(v[0], -lim[0]), lim[0]), min(max(v[1], -lim[1]), lim[1]), min(max(v[2], -lim[2]), lim[2]))
    return v


@kernel
def state_status(q, qd, max_speed):
    """OK, or NONFINITE for a non-finite state, or RUNAWAY for a joint speed above ``max_speed``."""
    finite = True
    fast = 0.0
    for i in range(3):
        finite = finite and math.isfinite(q[i]) and math.isfinite(qd[i])
        fast = max(fast, abs(qd[i]))
    if not finite:
        return NONFINITE
    return RUNAWAY if fast > max_speed else OK


@leaf
def record(rec, i, row):
    """Step 4: write one sample, the float tuple ``row``, into row i of the recording buffer ``rec``.

    ``row`` holds the components of the series of ``config.series.SERIES`` side by side, in its order (the layout
    ``config.series.layout`` gives): t, q, qd, v, e, e_hat, s, A, v_peak, cum, v_cmd.
    """
    for c in range(len(row)):
        rec[i, c] = row[c]


def simulate_loop(law, run, noise, rec):
    """Run the closed loop of ``run`` (a Run record) under the controller's compiled ``law`` and fill ``rec``.

    ``noise`` is the Noise record, ``rec`` the (samples, ``config.series.row_width``) recording buffer. Returns
    (status, samples recorded, stop time).
    """
    return loop_for(law)(run, noise, rec)


_LOOPS: dict = {}


@leaf
def plant_steps(q, qd, v, Y, d, q_init, h, substeps):
    """Step 5: ``substeps`` RK4 steps of (2.1) under the held v. Compiled once and shared by every controller's
    loop (not inlined into each): the plant is most of a loop's compile."""
    for _ in range(substeps):
        q, qd = rk4_step(q, qd, v, Y, d, q_init, h)
    return q, qd


def loop_for(law):
    """The compiled closed loop of one controller: ``closed_loop`` with ``law`` inlined, one cached entry per law.

    The law is a constant of the entry (a closure variable), not an argument: numba then inlines it as it inlines
    every kernel, and the loop is as fast as one written for that controller (docs/architecture.md, "Controllers").
    The entries of every law share one cache index, whose keys name the types of the law's record: a law
    defined outside the package (a test's) gets an entry compiled in each process instead, so that no process
    has to import a module it cannot find to read the index.
    """
    if law not in _LOOPS:
        ours = getattr(law, "__module__", "").startswith("tsm_pipeline.")

        def controller_loop(run, noise, rec):
            return closed_loop(law, run, noise, rec)

        _LOOPS[law] = (entry if ours else uncached_entry)(controller_loop)
    return _LOOPS[law]


@kernel
def closed_loop(law, run, noise, rec):
    """The closed loop of ``run`` under ``law``: steps 1-5 of the module docstring at each control instant.

    ``law(trig, seen, pt, state, model, bounds, run.ctl, scratch)`` returns (v, the rate of the controller's
    state, e_hat, s) (``controllers.base.Declaration``). Returns (status, samples recorded, stop time).
    """
    m, bnd, dif, sim = run.model, run.bounds, run.diff, run.sim
    Tc = sim.h * sim.substeps
    senses_task = run.needs.task_sensor  # reads e from the task-space sensor (the baseline (4.5) computes it)
    nt = run.needs.nt  # task dimension of the e the controller sees and differentiates
    use_est = dif.enabled and dif.use_estimates
    hw = sim.hardware
    moved = sim.noise or use_est or hw.q_res > 0.0  # the controller sees another q than the true one
    scratch = np.empty((3, 3, 3))  # the law's scratch (the TSM's true_norms option)
    pending = np.zeros((max(hw.delay, 1), 3))  # commands waiting for their delay
    q, qd = m.q_init, m.qd_init
    v = v_prev = state = y0 = y1 = z0 = z1 = e_true = ed_true = q_prev = e_prev = ZERO3
    cum_v = cum_v2 = cum_tv = peak = L = 0.0
    i_rec = until_record = 0
    status = OK
    t = 0.0
    for k in range(sim.n_steps + 1):
        t = k * Tc
        pt = desired_motion(m.traj_kind, m.traj_params, t)
        recording = until_record == 0  # k % record_every == 0, without an integer division per step
        until_record = sim.record_every - 1 if recording else until_record - 1
        # 1. sensors: true extended kinematics at the true q (the baseline needs it only to record e)
        trig = link_trig(q)
        if senses_task or recording:
            e_true, ed_true = task_error(trig, q, qd, pt, m)
        q_meas, e_meas = measure(q, e_true, noise, k, sim.noise, nt)
        q_meas, e_meas = quantize(q_meas, e_meas, pt, hw)
        # 2. differentiators (3.27)-(3.28) from t_(k-1) to t_k, L_q = L_e = Lambda_max (||v|| + E) (Section 4)
        if k == 0 and dif.enabled:
            y0, y1 = q_meas, (ZERO3 if dif.zero_init else qd)
            z0, z1 = e_meas, (ZERO3 if dif.zero_init else _task(ed_true, nt))
        elif dif.enabled:
            y0, y1 = differentiator_step(dif.scheme, y0, y1, q_prev, q_meas, L, dif.l0q, dif.l1q, Tc)
            if senses_task:
                z0, z1 = differentiator_step(dif.scheme, z0, z1, e_prev, e_meas, L, dif.l0e, dif.l1e, Tc)
        q_prev, e_prev = q_meas, e_meas
        # 3. the controller, on what it sees
        seen = Seen(y0 if use_est else q_meas, y1 if dif.enabled else qd, z0 if use_est else e_meas,
                    z1 if dif.enabled else _task(ed_true, nt))
        v_cmd, rate, e_shown, s_shown = law(link_trig(seen.q) if moved else trig, seen, pt, state, m, bnd, run.ctl,
                                            scratch)
        state = axpy3(state, Tc, rate)  # the controller's state (the integral of (3.10)) by forward Euler
        nc2 = v_cmd[0] * v_cmd[0] + v_cmd[1] * v_cmd[1] + v_cmd[2] * v_cmd[2]
        finite = math.isfinite(nc2)
        if dif.enabled and finite:  # the differentiators' L for the next step, from the command
            L = bnd.Lambda_max * (math.sqrt(nc2) + bound_E(seen.q, seen.qd, m.q_init, bnd))
        v = actuate(v_cmd, k, hw, pending)
        nv2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
        nv = math.sqrt(nv2)
        # 4. torque metrics at the control rate, and the sample at t_k
        if k > 0:
            cum_tv += dist3(v, v_prev)
        peak = peak if nv <= peak else nv  # max(peak, nv) that keeps a non-finite ||v||
        if recording:
            A = objective_value(q, m.objective)  # in config.series.SERIES' order
            record(rec, i_rec, (t,) + q + qd + v + e_true + e_shown + s_shown + (A, peak, cum_v, cum_v2, cum_tv)
                   + v_cmd)
            i_rec += 1
            peak = 0.0
        if not finite:
            status = NONFINITE
            break
        cum_v += nv * Tc
        cum_v2 += nv2 * Tc
        v_prev = v
        if k == sim.n_steps:
            break
        # 5. plant, Eq. (2.1), under the held torque
        q, qd = plant_steps(q, qd, v, m.Y, m.d, m.q_init, sim.h, sim.substeps)
        status = state_status(q, qd, sim.max_speed)
        if status != OK:
            t = (k + 1) * Tc
            break
    return status, i_rec, t
