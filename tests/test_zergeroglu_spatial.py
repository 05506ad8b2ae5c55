"""The baseline (4.5) on the spatial position task (m = 3) of the generic core (control.zergeroglu.serial_law).

- One control step on the spatial 7R arm ``arm7`` (r = 4) at 20 random states equals (4.5) written out in numpy:
  j# = j^T (j j^T)^-1 of the controller's kinematics (a chain 3 % longer than the plant's), qd_r, r and e^e to
  1e-13; d/dt(qd_r) against the module docstring's analytic formula (P, Pd as matrices) to 1e-12 and against central
  differences of qd_r(q, t) along (q + tau qd, t + tau) to 1e-7; v = M ar + C(q, qd) qd_r + G + d0 (q - q(0)) +
  d1 qd + K r - j^T e^e + v_R with M by the CRBA and the Christoffel C of its central differences, to 1e-9; for the
  defaults and for the options as printed with the implicit v_R.
- (slow) (4.5) tracks the lifted circle from 0.15 m off it (``circle_around``) on arm7's spatial position task, to
  2e-5 m after 0.5 s (measured 8.9e-6 m; under the friction (2.3), whose viscous part d0, d1 it models).
- A pose task is still refused, with the field to change.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from arms import arm7
from test_pose_loops import FRICTION, Q0, circle_around, late

from tsm_pipeline.config.schemas import RunConfig
from tsm_pipeline.control.zergeroglu import serial_step
from tsm_pipeline.controllers.registry import declaration
from tsm_pipeline.model import serial as se
from tsm_pipeline.model.extended import SPATIAL_POSITION
from tsm_pipeline.model.trajectories import desired_pose
from tsm_pipeline.sim.compile import bounds_params
from tsm_pipeline.sim.serial_loop import control_step_into
from tsm_pipeline.sim.serial_run import serial_run, serial_run_from_config, serial_work, simulate_serial

NO_MODEL = SimpleNamespace(Y=(), d=(math.nan, math.nan), X=(), X_hat=())  # the generic core's record reads neither


def zerg_run(t_final: float, chain_hat=None, dt: float = 1e-5, **ctl):
    """(4.5) on arm7's spatial position task along the lifted circle; it shows r (n = 7) as s, e^e (m = 3) as e_hat."""
    chain = arm7()
    cfg = RunConfig.model_validate({"controller": {"kind": "zergeroglu", **ctl}})
    record = declaration("zergeroglu").record(cfg, NO_MODEL)
    return serial_run(chain, None, record, bounds_params(cfg), q0=Q0, chain_hat=chain if chain_hat is None else
                      chain_hat, trajectory=circle_around(chain, Q0), t_final=t_final, space=SPATIAL_POSITION,
                      friction=FRICTION, dt=dt, control_period=dt, nt=3, ns=chain.n)


def reference(run, q, qd, t):
    """(qd_r, d/dt qd_r, e^e) of (4.5) in numpy at (q, qd, t): P = (j j^T)^-1, Pd = -P (jd j^T + j jd^T) P."""
    zp, obj, hat = run.ctl, run.objective, run.chain_hat
    d = desired_pose(run.traj_kind, run.traj_params, t)
    J6, _, dJ6 = (a.copy() for a in se.jacobians(hat, q, qd))
    j, jd = J6[:3], np.einsum("ikl,l->ik", dJ6[:3], qd)
    ee = se.frames(hat, q)[3].copy() - d["p"]
    P = np.linalg.inv(j @ j.T)
    Pd = -P @ (jd @ j.T + j @ jd.T) @ P
    jp, jpd = j.T @ P, jd.T @ P + j.T @ Pd
    x, xd = d["v"] - zp.alpha * ee, d["a"] - zp.alpha * (j @ qd - d["v"])
    g, gd, kn = obj.cK * (q - obj.q_rest), obj.cK * qd, zp.null_sign * zp.k_null
    qr = jp @ x + kn * (g - jp @ j @ g)
    ar = jpd @ x + jp @ xd + kn * (gd - jpd @ j @ g - jp @ jd @ g - jp @ j @ gd)
    return qr, ar, ee


def christoffel(chain, q, qd, h=1e-6):
    """C(q, qd) of Eq. (2.1) from central differences of the CRBA's M: C_ij = sum_k c_ijk qd_k."""
    n = len(q)
    dM = np.empty((n, n, n))
    for k in range(n):
        dq = np.zeros(n)
        dq[k] = h
        dM[:, :, k] = (se.mass_matrix(chain, q + dq) - se.mass_matrix(chain, q - dq)) / (2 * h)
    c = 0.5 * (dM + np.einsum("ikj->ijk", dM) - np.einsum("jki->ijk", dM))  # c_ijk of the Christoffel symbols
    return np.einsum("ijk,k->ij", c, qd)


def torque(run, q, qd, qr, ar, ee):
    """v of (4.5) from its reference motion: Theta Y_hat (4.1) with the true chain, - j^T e^e, K r, v_R."""
    zp, chain, d = run.ctl, run.chain_m, run.d
    r = zp.r_sign * (qr - qd)
    nr = np.linalg.norm(r)
    rob = zp.Delta / max(nr, zp.hb * zp.Delta) if zp.implicit else zp.Delta**2 / (nr * zp.Delta + zp.eps_R)
    theta = (se.mass_matrix(chain, q) @ ar + christoffel(chain, q, qd) @ qr + se.gravity_torque(chain, q)
             + d[0] * (q - run.q_init) + d[1] * qd)
    j = se.jacobians(run.chain_hat, q, qd)[0][:3].copy()
    return theta + zp.K * r - j.T @ ee + rob * r, r


def test_christoffel_oracle_gives_the_rneas_c_qd(rng):
    """The oracle's C(q, qd) qd is the RNEA's (model.serial.coriolis_times_qd), so the polarisation is checked by an
    independent C."""
    chain = arm7()
    q, qd = Q0 + rng.uniform(-0.3, 0.3, 7), rng.uniform(-1.0, 1.0, 7)
    c_qd = se.coriolis_times_qd(chain, q, qd).copy()
    np.testing.assert_allclose(christoffel(chain, q, qd) @ qd, c_qd, rtol=0, atol=1e-8 * np.abs(c_qd).max())


OPTIONS = {"defaults": {}, "as_printed_implicit": {"r_sign": "as_printed", "null_space_sign": "as_printed",
                                                    "robust_term": "implicit"}}


@pytest.mark.parametrize("options", list(OPTIONS))
def test_one_step_on_the_spatial_position_task_is_the_law_written_out(options, rng):
    run = zerg_run(1.0, chain_hat=arm7(1.03), **OPTIONS[options])
    work, n, h = serial_work(run), run.chain.n, 1e-6
    worst = {"qr": 0.0, "ar": 0.0, "ar_fd": 0.0, "v": 0.0}
    for _ in range(20):
        q, qd, t = Q0 + rng.uniform(-0.3, 0.3, n), rng.uniform(-1.0, 1.0, n), rng.uniform(0.0, 5.0)
        work.q[:], work.qd[:] = q, qd
        control_step_into(serial_step, run, work, t)
        qr, ar, ee = reference(run, q, qd, t)
        ar_fd = (reference(run, q + h * qd, qd, t + h)[0] - reference(run, q - h * qd, qd, t - h)[0]) / (2 * h)
        v, r = torque(run, q, qd, qr, ar, ee)
        np.testing.assert_allclose(work.e[:3], ee, rtol=0, atol=1e-14)  # the e^e of its kinematics
        np.testing.assert_allclose(work.s, r, rtol=0, atol=1e-13 * np.abs(r).max())  # r, shown as s
        for name, ours, ref in (("qr", work.u, qr), ("ar", work.a, ar), ("ar_fd", work.a, ar_fd), ("v", work.v, v)):
            worst[name] = max(worst[name], float(np.abs(ours - ref).max() / np.abs(ref).max()))
    # measured 1.7e-15, 5.3e-15, 1.5e-9 (the differences' truncation) and 7.3e-12 (the Christoffel's differences)
    assert worst["qr"] < 1e-13 and worst["ar"] < 1e-12 and worst["ar_fd"] < 1e-7 and worst["v"] < 1e-9, worst


def test_a_pose_task_is_refused():
    with pytest.raises(ValueError, match=r"\(4.5\) on the generic core tracks a position task only"):
        serial_run_from_config({"controller": {"kind": "zergeroglu"}, "task": {"kind": "pose"},
                                "robot": {"kind": "planar", "links": [
                                    {"length": 0.4, "mass": 3.0, "com": 0.2, "inertia": 0.04}] * 4}})


@pytest.mark.slow
def test_zergeroglu_tracks_the_lifted_circle_on_a_spatial_7r():
    res = simulate_serial(zerg_run(3.0), kind="zergeroglu")
    assert res.status == "ok"
    assert np.abs(late(res, 0.0)[0, :3]).max() == pytest.approx(0.15)
    assert np.abs(late(res, 0.5)[:, :3]).max() < 2e-5  # measured 8.9e-6 m over [0.5, 3] s, 3.8e-6 over [2.5, 3]
    assert np.abs(res.recording.v[res.recording.t >= 0.5]).max() < 100.0  # measured 58 N m
