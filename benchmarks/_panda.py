"""The Panda's plant step (issue 22 item 6) three ways, for ``bench_sim.py``: the generic core compiled, the same
plant driven from Python through Pinocchio, and the closed-form 3R step as the yardstick.

- ``generic``: one RK4 step of (2.1) with the friction (2.3) by ``model.serial.rk4_step`` on the chain exported
  from the URDF (``sim.urdf_chain``), compiled without reference counting as the generic loop runs it;
- ``pinocchio``: the same RK4 stages written in Python, each stage's qdd = ``pin.aba(model, data, q, qd, tau - D)``
  with D of (2.3) in numpy, on Pinocchio's own reduced model of the same file;
- the closed-form 3R RK4 step of the paper's arm (``model.dynamics.rk4_step``).

All three start at the URDF's reference posture (the 3R at the paper's q(0)) with qd = 0.1 rad/s per joint under a
constant torque G(q(0)), with the paper's friction constants at every joint; a cross-check prints max |q_generic -
q_pinocchio| after the same steps.
"""

from __future__ import annotations

import math
import time

import numpy as np

from tsm_pipeline.config.schemas import Friction, RunConfig

PANDA = {"kind": "urdf", "model": "panda"}
H = 1e-5  # s, the paper's integration step


def available() -> str | None:
    """None if the extra [robots] is installed, else why the Panda rows are left out."""
    from tsm_pipeline.config.urdf import MissingExtra, packaged_files, require_pinocchio

    try:
        require_pinocchio()
        packaged_files("panda")
    except MissingExtra as exc:
        return str(exc)
    return None


def _friction(d, q, qd, q_init):
    """D of Eq. (2.3) per joint, d (5, n), in numpy (``model.serial.friction``)."""
    ex = np.exp(-d[4] * float(qd @ qd))
    return d[0] * (q - q_init) + d[1] * qd + (d[2] + d[3] * ex) * np.sign(qd)


def pinocchio_steps(model, data, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, d: np.ndarray, q_init: np.ndarray,
                    h: float, n_steps: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """n_steps RK4 steps of h of (2.1) with the friction (2.3) under a constant torque ``tau``, from Python, each
    stage's qdd by pin.aba on Pinocchio's ``model``; returns (q, qd). Also the plant of tests/test_urdf.py's
    closed-loop oracle."""
    import pinocchio as pin

    def accel(qs, vs):
        return pin.aba(model, data, qs, vs, tau - _friction(d, qs, vs, q_init))

    for _ in range(n_steps):
        a1 = accel(q, qd)
        q2, v2 = q + 0.5 * h * qd, qd + 0.5 * h * a1
        a2 = accel(q2, v2)
        q3, v3 = q + 0.5 * h * v2, qd + 0.5 * h * a2
        a3 = accel(q3, v3)
        q4, v4 = q + h * v3, qd + h * a3
        a4 = accel(q4, v4)
        q = q + h / 6.0 * (qd + 2.0 * v2 + 2.0 * v3 + v4)
        qd = qd + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return q, qd


class PandaPlant:
    """The Panda's two plant steps on one start state (module docstring)."""

    def __init__(self):
        from tsm_pipeline.model import serial as se
        from tsm_pipeline.model.chain import chain_data, friction_coefficients
        from tsm_pipeline.sim.urdf_chain import pinocchio_model, urdf_chain

        robot = RunConfig.model_validate({"robot": PANDA}).robot
        self.chain = urdf_chain(robot)
        self.model, _ = pinocchio_model(robot)
        self.pdata = self.model.createData()
        self.data = chain_data(self.chain)
        f = Friction()
        self.d = friction_coefficients([f.d0, f.d1, f.d2, f.d3, f.d4], self.chain.n)
        self.q0 = np.array(robot.q_init)
        self.qd0 = np.full(self.chain.n, 0.1)
        self.tau = se.gravity_torque(self.chain, self.q0).copy()

    def generic(self, n_steps: int) -> tuple[float, np.ndarray]:
        """(CPU seconds, q) of n_steps compiled RK4 steps."""
        from _kernels import serial_plant_only

        q, qd = self.q0.copy(), self.qd0.copy()
        c0 = time.process_time()
        serial_plant_only(self.chain, self.data, q, qd, self.tau, self.d, self.q0, H, n_steps)
        return time.process_time() - c0, q

    def pinocchio(self, n_steps: int) -> tuple[float, np.ndarray]:
        """(CPU seconds, q) of n_steps RK4 steps from Python through pin.aba."""
        c0 = time.process_time()
        q, _ = pinocchio_steps(self.model, self.pdata, self.q0.copy(), self.qd0.copy(), self.tau, self.d, self.q0, H,
                               n_steps)
        return time.process_time() - c0, q


def measure(repeats: int, n_generic: int, n_pinocchio: int, closed_form) -> dict:
    """Best CPU us per step of each, round-robin over ``repeats``; ``closed_form(n)`` gives (wall, CPU) of n closed-form
    3R steps. Also the cross-check max |dq| after n_pinocchio steps."""
    plant = PandaPlant()
    plant.generic(10)  # compile
    plant.pinocchio(10)
    closed_form(10)
    best = {"generic": math.inf, "pinocchio": math.inf, "closed_form": math.inf}
    for _ in range(repeats):
        best["generic"] = min(best["generic"], plant.generic(n_generic)[0] / n_generic)
        best["pinocchio"] = min(best["pinocchio"], plant.pinocchio(n_pinocchio)[0] / n_pinocchio)
        best["closed_form"] = min(best["closed_form"], closed_form(n_generic)[1] / n_generic)
    dq = float(np.abs(plant.generic(n_pinocchio)[1] - plant.pinocchio(n_pinocchio)[1]).max())
    return {**{k: 1e6 * v for k, v in best.items()}, "dq": dq, "n": plant.chain.n}
