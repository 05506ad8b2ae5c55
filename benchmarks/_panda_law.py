"""The Panda's closed loop (issue 22 item 6) driven from Python through Pinocchio, as a peer of the compiled generic
core, for ``bench_sim.py``: the TSM law (3.10), (3.23), (3.13) of the default run written in numpy, its kinematics
from Pinocchio, and the plant by RK4 over ``pin.aba`` with the friction (2.3) (``_panda.pinocchio_steps``).

The run is ``RUN``: the Panda of its URDF, the spatial position task (m = 3, r = 4), the objective A of (2.9) on with
the reduced-gradient basis, the boundary layer (3.23), exact velocities, the paper's bounds. Per control step, in the
order of ``sim.serial_loop.closed_loop``:

1. the sensor at the true state, Eqs (2.8)-(2.10): from Pinocchio the end-effector frame's position p_e, the task
   rows j (m, n) of its Jacobian (``LOCAL_WORLD_ALIGNED``, linear rows) and dj[:, k, l] = d j[:, k] / d q_l
   (``getFrameKinematicHessian``, module note below); in numpy g = grad A = c_A K_A (q - q_rest), the
   reduced-gradient basis Z = [-j_B^-1 j_R; I] of the run's basic joints and dZ/dq_l = [-j_B^-1 (dj/dq_l) Z; 0], the
   extended task e = (p_e - p_d, e^a), e^a = Z^T g, its Jacobian J = [j; d e^a/dq] with
   d e^a_a/dq_k = sum_i dZ_ia/dq_k g_i + Z_ka (c_A K_A)_k, e-dot = J qd - (p_d', 0) and the desired acceleration
   (p_d'', 0);
2. the law on what the controller sees (exact: the true q, qd): J_hat, the same extended Jacobian of the estimated
   chain (evaluated again, as the compiled step does; the default run's estimate has the true kinematics), the
   integrand w = lambda0 sig(e)^alpha1 + lambda1 sig(e-dot)^alpha2 and s = e-dot + int w of (3.10), the gain
   (c/a)(V + W + c') with V = ||w - pdd||, E of (2.14), (2.4) and W of (3.9) from the bounds (2.15)
   c3 + c4 ||q - q_rest||, c5 + c6 ||q - q_rest||, u = -gain s/||s|| or -gain s/epsilon inside the boundary layer
   (3.23), and v = J_hat^T u (3.13); the integral by forward Euler over the control period;
3. the plant (2.1), (2.3) over the control period under the held v, one RK4 step of ``pin.aba`` per stage.

Pinocchio 4.1's ``getFrameKinematicHessian`` returns the (6, n, n) tensor's column-major buffer read as a C-ordered
array: H[i, k, l] = d J_ik / d q_l (ours, ``model.serial.kinematic_hessian``) is that buffer reshaped in Fortran
order, not the array's own [i, k, l] (``hessian``; tests/test_panda_law_peer.py checks it against differences of
the Jacobian).
"""

from __future__ import annotations

import time

import numpy as np
from _panda import pinocchio_steps

RUN = {"robot": {"kind": "urdf", "model": "panda"}, "controller": {"kind": "tsm", "switching": "boundary_layer"}}


def hessian(model, data, frame: int) -> np.ndarray:
    """dJ[i, k, l] = d J_ik / d q_l of the frame's ``LOCAL_WORLD_ALIGNED`` Jacobian, after
    ``pin.computeJointKinematicHessians`` (module docstring: Pinocchio's buffer in Fortran order)."""
    import pinocchio as pin

    return np.reshape(pin.getFrameKinematicHessian(model, data, frame, pin.LOCAL_WORLD_ALIGNED).ravel(),
                      (6, model.nv, model.nv), order="F")


def _sig(x: np.ndarray, p: float) -> np.ndarray:
    """sig(x)^p = sign(x) |x|^p per component (``control.tsm.sig``)."""
    return np.sign(x) * np.abs(x) ** p


class PandaLaw:
    """The closed loop of ``RUN`` from Python through Pinocchio (module docstring), on the compiled run's constants
    (``sim.serial_run.serial_run_from_config``): its Tsm record, bounds, objective, trajectory and friction."""

    def __init__(self):
        import pinocchio as pin

        from tsm_pipeline.model.trajectories import CIRCLE_3D
        from tsm_pipeline.sim.serial_run import serial_run_from_config
        from tsm_pipeline.sim.urdf_chain import pinocchio_model

        self.pin = pin
        self.run, cfg = serial_run_from_config(RUN)
        run = self.run
        if run.traj_kind != CIRCLE_3D or not np.array_equal(run.chain.joint_p, run.chain_hat.joint_p):
            raise ValueError("the peer follows the default run: the lifted circle, J_hat of the true kinematics")
        self.model, self.frame = pinocchio_model(cfg.robot)
        self.data, self.plant_data = self.model.createData(), self.model.createData()
        obj = run.objective
        self.n, self.m = run.chain.n, obj.m
        self.basic, self.rest = obj.basic[: self.m], obj.basic[self.m:]
        self.Tc = run.h * run.substeps
        p = np.asarray(run.traj_params)
        self.c, self.u, self.w_plane = p[0:3], p[3:6], p[6:9]
        self.radius, self.omega, self.phase = p[9], p[10], p[11]

    def desired(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p_d, p_d', p_d'') of the lifted circle at t: c + r (cos(omega t + phase) u + sin(omega t + phase) v)
        (``model.trajectories.CIRCLE_3D``)."""
        r, w = self.radius, self.omega
        ca, sa = np.cos(w * t + self.phase), np.sin(w * t + self.phase)
        return (self.c + r * (ca * self.u + sa * self.w_plane), r * w * (-sa * self.u + ca * self.w_plane),
                -r * w * w * (ca * self.u + sa * self.w_plane))

    def extended(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(f, J): the extended task f = (p_e, e^a) and its Jacobian J = [j; d e^a/dq] at q, Eqs (2.8)-(2.10)."""
        pin, model, data, m = self.pin, self.model, self.data, self.m
        obj = self.run.objective
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacement(model, data, self.frame)
        j = pin.getFrameJacobian(model, data, self.frame, pin.LOCAL_WORLD_ALIGNED)[:m]
        pin.computeJointKinematicHessians(model, data, q)
        dj = hessian(model, data, self.frame)[:m]
        B, R = self.basic, self.rest
        jB = j[:, B]
        Z = np.zeros((self.n, self.n - m))
        Z[B] = -np.linalg.solve(jB, j[:, R])
        Z[R] = np.eye(self.n - m)
        djZ = np.einsum("ikl,ka->ial", dj, Z)  # (dj/dq_l) Z[:, a]
        dZ = np.zeros((self.n, self.n - m, self.n))
        dZ[B] = -np.linalg.solve(jB, djZ.reshape(m, -1)).reshape(djZ.shape)
        g = obj.cK * (q - obj.q_rest)
        f = np.concatenate((data.oMf[self.frame].translation, Z.T @ g))
        J = np.vstack((j, (Z * obj.cK[:, None]).T + np.einsum("iak,i->ak", dZ, g)))
        return f, J

    def sense(self, q: np.ndarray, qd: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Step 1: (e, e-dot, pdd) at (q, qd) against the lifted circle at t, Eq. (2.10)."""
        p, pv, pa = self.desired(t)
        f, J = self.extended(q)
        m = self.m
        e, ed, pdd = f.copy(), J @ qd, np.zeros(self.n)
        e[:m] -= p
        ed[:m] -= pv
        pdd[:m] = pa
        return e, ed, pdd

    def law(self, q: np.ndarray, qd: np.ndarray, t: float, integral: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Steps 1-2 at (q, qd, t) with the integral of (3.10): (v, w), v = J_hat^T u of (3.13) with the boundary
        layer (3.23), w the integrand of (3.10)."""
        run = self.run
        ctl, bnd, obj = run.ctl, run.bounds, run.objective
        e, ed, pdd = self.sense(q, qd, t)
        _, J_hat = self.extended(q)
        w = ctl.lambda0 * _sig(e, ctl.alpha1) + ctl.lambda1 * _sig(ed, ctl.alpha2)  # (3.10)
        s = ed + integral
        V = np.linalg.norm(w - pdd)
        nqd = np.linalg.norm(qd)
        d = bnd.dbar  # E = c1 ||qd||^2 + c2 + alpha_0, (2.14), (2.4)
        E = bnd.c1 * nqd**2 + bnd.c2 + (d[0] * np.linalg.norm(q - run.q_init) + d[1] * nqd + d[2]
                                        + d[3] * np.exp(-d[4] * nqd**2))
        r = np.linalg.norm(q - obj.q_rest)
        W = (bnd.c3 + bnd.c4 * r) * bnd.Lambda_max * E + (bnd.c5 + bnd.c6 * r) * nqd**2  # (2.15), (3.9)
        gain = ctl.c / bnd.a * (V + W + ctl.c_prime)
        ns = np.linalg.norm(s)
        u = -gain * s / (ctl.epsilon if ns < ctl.epsilon else ns)  # (3.12), (3.23)
        return J_hat.T @ u, w

    def steps(self, n_steps: int) -> tuple[np.ndarray, np.ndarray]:
        """n_steps control steps of the closed loop from the run's start (module docstring); returns (q, qd)."""
        run = self.run
        q, qd, integral = run.q_init.copy(), run.qd_init.copy(), np.zeros(self.n)
        for k in range(n_steps):
            v, w = self.law(q, qd, k * self.Tc, integral)
            integral = integral + self.Tc * w
            q, qd = pinocchio_steps(self.model, self.plant_data, q, qd, v, run.d, run.q_init, run.h, run.substeps)
        return q, qd


def oracle(peer: PandaLaw, n_states: int = 10, seed: int = 6) -> float:
    """max over random states near q(0) of max |v_python - v_compiled| / max |v_compiled|: the peer's law against the
    compiled step (``sim.serial_loop.control_step_into`` of ``control.tsm_serial.serial_step``) from the same
    (q, qd, t, integral); every other state inside the boundary layer (3.23), its integral -e-dot to within 0.01
    per component."""
    from tsm_pipeline.control.tsm_serial import serial_step
    from tsm_pipeline.sim.serial_loop import control_step_into
    from tsm_pipeline.sim.serial_run import serial_work

    run = peer.run
    work, n = serial_work(run), peer.n
    rng = np.random.default_rng(seed)
    worst = 0.0
    for i in range(n_states):
        work.q[:] = run.q_init + rng.uniform(-0.3, 0.3, n)
        work.qd[:] = rng.uniform(-1.0, 1.0, n)
        work.integral[:] = rng.uniform(-0.5, 0.5, n)
        t = rng.uniform(0.0, 5.0)
        if i % 2:
            control_step_into(serial_step, run, work, t)
            work.integral[:] = -work.ed + rng.uniform(-0.01, 0.01, n)
        control_step_into(serial_step, run, work, t)
        v, _ = peer.law(work.q.copy(), work.qd.copy(), t, work.integral.copy())
        worst = max(worst, float(np.abs(v - work.v).max() / np.abs(work.v).max()))
    return worst


def measure(peer: PandaLaw, n_steps: int, repeats: int) -> float:
    """Best wall us per control step of the peer's closed loop (sense, law, plant) over n_steps from the start."""
    peer.steps(2)  # warm-up
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        peer.steps(n_steps)
        best = min(best, (time.perf_counter() - t0) / n_steps)
    return 1e6 * best
