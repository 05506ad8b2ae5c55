"""A Pinocchio-driven reference of the TSM closed loop on a URDF arm, in plain Python (the oracle of test_urdf.py).

Nothing of the generic core: Pinocchio gives the end effector's position, its frame Jacobian (LOCAL_WORLD_ALIGNED,
linear rows: the spatial position task j, m = 3) and each dj/dq_l (the Jacobian's time variation at qd = e_l), and
the plant's accelerations (``pin.aba``); numpy does the rest, from the paper's equations:

- the extended task (2.8)-(2.10) with the reduced-gradient basis Z = [-j_B^-1 j_R; I_r] (docs/interpretation.md,
  "Redundancy of any degree"): e^a = Z^T grad A, d e^a_a/dq_k = sum_i dZ_ia/dq_k g_i + Z_ka (c_A K_A)_k, with
  dZ/dq_l = [-j_B^-1 (dj/dq_l) Z; 0] and grad A = g = c_A K_A (q - q_rest), Eq. (2.9);
- the task-space sensor e = (p_e - p_d, e^a), e-dot = J qd - (p_d', 0);
- the law (3.10), (3.13) with the boundary layer (3.23), E (2.14) with alpha_0 (2.4), W (3.9) with the bounds
  (2.15) c3 + c4 ||q - q_rest||, c5 + c6 ||q - q_rest||; s = e-dot + the forward-Euler integral of
  lambda0 sig(e)^alpha1 + lambda1 sig(e-dot)^alpha2;
- the plant (2.1) with the friction (2.3) per joint, RK4 with v held over the control period.

The desired motion is the circle of ``trajectory: {kind: circle3d}``: c + r (cos(omega t + phase) u + sin(omega t +
phase) v), u the base x axis projected into the plane, v = normal x u.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def circle(tr, t: float):
    """(p_d, p_d', p_d'') of a circle3d section at t (of a planar circle: its (x, y))."""
    if tr.kind == "circle":
        a, r, w = tr.omega * t + tr.phase, tr.radius, tr.omega
        c, s = math.cos(a), math.sin(a)
        return (np.array(tr.center) + r * np.array([c, s]), r * w * np.array([-s, c]), -r * w * w * np.array([c, s]))
    nrm = np.array(tr.normal, float)
    x = np.array([1.0, 0.0, 0.0]) if abs(nrm[0]) < 1.0 - 1e-12 else np.array([0.0, 1.0, 0.0])
    u = x - (x @ nrm) * nrm
    u /= np.linalg.norm(u)
    v = np.cross(nrm, u)
    a = tr.omega * t + tr.phase
    r, w = tr.radius, tr.omega
    c, s = math.cos(a), math.sin(a)
    return (np.array(tr.center) + r * (c * u + s * v), r * w * (-s * u + c * v), -r * w * w * (c * u + s * v))


class ExtendedTask:
    """The extended position task of a Pinocchio model at q: (f, J), module docstring; m = 3 (x, y, z), or 2 (x, y)."""

    def __init__(self, model, frame: int, q_rest, cK, m: int = 3):
        self.model, self.frame, self.data, self.m = model, frame, model.createData(), m
        self.q_rest, self.cK = np.asarray(q_rest, float), np.asarray(cK, float)

    def __call__(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        model, data, n, m = self.model, self.data, self.model.nv, self.m
        j = pin.computeFrameJacobian(model, data, q, self.frame, LWA)[:m].copy()
        pe = data.oMf[self.frame].translation[:m].copy()  # computeFrameJacobian updated the frame placement
        dj = np.empty((n, m, n))
        for l in range(n):
            pin.computeJointJacobiansTimeVariation(model, data, q, np.eye(n)[l])
            dj[l] = pin.getFrameJacobianTimeVariation(model, data, self.frame, LWA)[:m]
        jB_inv = np.linalg.inv(j[:, :m])
        Z = np.vstack([-jB_inv @ j[:, m:], np.eye(n - m)])
        dZ = np.stack([np.vstack([-jB_inv @ (dj[l] @ Z), np.zeros((n - m, n - m))]) for l in range(n)], axis=2)
        g = self.cK * (q - self.q_rest)
        Ja = np.einsum("iak,i->ak", dZ, g) + Z.T * self.cK
        return np.concatenate([pe, Z.T @ g]), np.vstack([j, Ja])


def sig(x: np.ndarray, p: float) -> np.ndarray:
    return np.sign(x) * np.abs(x) ** p


def law(q, qd, e, ed, pdd, integral, J_hat, q_init, q_rest, ctl, bnd):
    """(v, w, s) of (3.10), (3.13), (3.23) with the objective (module docstring)."""
    w = ctl.lambda0 * sig(e, ctl.alpha1) + ctl.lambda1 * sig(ed, ctl.alpha2)
    V = np.linalg.norm(w - pdd)
    s = ed + integral
    nqd = np.linalg.norm(qd)
    d = bnd.dbar
    alpha0 = d[0] * np.linalg.norm(q - q_init) + d[1] * nqd + d[2] + d[3] * math.exp(-d[4] * nqd * nqd)
    E = bnd.c1 * nqd**2 + bnd.c2 + alpha0
    r = np.linalg.norm(q - q_rest)
    W = (bnd.c3 + bnd.c4 * r) * bnd.Lambda_max * E + (bnd.c5 + bnd.c6 * r) * nqd**2
    gain = ctl.c / bnd.a * (V + W + ctl.c_prime)
    ns = np.linalg.norm(s)
    scale = -gain / ctl.epsilon if ns < ctl.epsilon else -gain / ns
    return scale * (J_hat.T @ s), w, s


def friction(d, q, qd, q_init):
    """D of Eq. (2.3) per joint, d (5, n)."""
    ex = np.exp(-d[4] * float(qd @ qd))
    return d[0] * (q - q_init) + d[1] * qd + (d[2] + d[3] * ex) * np.sign(qd)


def closed_loop(cfg, run, model, frame, model_hat=None, m: int = 3):
    """The reference run of ``cfg`` (its SerialRun ``run`` gives the law's constants: the Tsm record, the bounds,
    q_rest, c_A K_A and the friction): (t, q, v) at the recorded samples."""
    sim = cfg.simulation
    Tc, h = sim.control_period, sim.dt
    q0, qd = np.array(run.q_init), np.array(run.qd_init)
    q_rest, cK, d = np.array(run.objective.q_rest), np.array(run.objective.cK), np.array(run.d)
    task = ExtendedTask(model, frame, q_rest, cK, m)
    task_hat = task if model_hat is None else ExtendedTask(model_hat, frame, q_rest, cK, m)
    pdata = model.createData()
    n = model.nv
    q, integral = q0.copy(), np.zeros(n)
    rows = []

    def accel(qs, vs, tau):
        return pin.aba(model, pdata, qs, vs, tau - friction(d, qs, vs, q0))

    for k in range(sim.n_steps + 1):
        t = k * Tc
        p, pd, pdd = circle(cfg.trajectory, t)
        f, J = task(q)
        e, ed = f.copy(), J @ qd
        e[:m] -= p
        ed[:m] -= pd
        _, J_hat = task_hat(q)
        v, w, _ = law(q, qd, e, ed, np.concatenate([pdd, np.zeros(n - m)]), integral, J_hat, q0, q_rest, run.ctl,
                      run.bounds)
        integral = integral + Tc * w
        if k % sim.record_every == 0:
            rows.append((t, q.copy(), v.copy()))
        if k == sim.n_steps:
            break
        for _ in range(sim.substeps):
            a1 = accel(q, qd, v)
            q2, v2 = q + 0.5 * h * qd, qd + 0.5 * h * a1
            a2 = accel(q2, v2, v)
            q3, v3 = q + 0.5 * h * v2, qd + 0.5 * h * a2
            a3 = accel(q3, v3, v)
            q4, v4 = q + h * v3, qd + h * a3
            a4 = accel(q4, v4, v)
            q = q + h / 6.0 * (qd + 2.0 * v2 + 2.0 * v3 + v4)
            qd = qd + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    t, qs, vs = zip(*rows, strict=True)
    return np.array(t), np.array(qs), np.array(vs)
