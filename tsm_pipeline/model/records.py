"""Flat, typed parameter records that the compiled core reads (built from a RunConfig by ``sim.compile``).

Named tuples are plain Python outside numba and typed records inside it, so the same step code runs
compiled and under NUMBA_DISABLE_JIT=1. Vectors of the parameter records are tuples of floats, not
arrays: numba passes them by value, so the hot path holds no array references (no reference
counting, nothing that stops the compiler from inlining and keeping them in registers).
"""

from __future__ import annotations

from collections import namedtuple

# Plant, kinematics, objective and reference. Vectors are tuples of float.
Model = namedtuple(
    "Model",
    [
        "X",  # (3,) true link lengths [m]
        "X_hat",  # (3,) estimated link lengths [m]
        "Y",  # (9,) true regressor parameters of M and G, Eqs (4.2), (4.4)
        "d",  # (5,) true friction d0..d4, Eq. (2.3)
        "q_init",  # (3,) initial posture q(0) [rad]
        "qd_init",  # (3,) initial velocity [rad/s]
        "objective",  # Objective
        "traj_kind",  # int, trajectories.CIRCLE / SETPOINT / LEMNISCATE
        "traj_params",  # (5,) trajectory parameters
    ],
)

# The objective A of Eq. (2.9) and the null-space row N of Eq. (2.8) that maps its gradient to e^a.
Objective = namedtuple(
    "Objective",
    [
        "q_rest",  # (3,) rest posture of A [rad]
        "cK",  # (3,) c_A K_A, the diagonal of the Hessian of A
        "normalized",  # bool: unit null-space row N
    ],
)

# Known bounds shared by the TSM controller and the differentiators' L(t).
Bounds = namedtuple(
    "Bounds",
    ["a", "Lambda_max", "c1", "c2", "c3", "c4", "c5", "c6", "dbar"],  # dbar (5,)
)

# Levant differentiators (3.27)-(3.28) and their discretisation.
Diff = namedtuple(
    "Diff",
    [
        "enabled",  # bool: estimate qd and e-dot (velocities: differentiator)
        "use_estimates",  # bool: feed y0, z0 to the controller in place of raw q, e
        "l0q", "l1q", "l0e", "l1e",  # lambda-hat gains
        "zero_init",  # bool: start y1 = z1 = 0 instead of the exact initial values
        "scheme",  # int: discretisation, differentiator.EXPLICIT_EULER / SEMI_IMPLICIT / IMPLICIT / EIGENVALUE
    ],
)

Sim = namedtuple(
    "Sim",
    ["n_steps", "substeps", "h", "record_every", "max_speed", "noise", "hardware"],  # noise: bool; Hardware
)

# Hardware effects of the servo loop (all off by default).
Hardware = namedtuple(
    "Hardware",
    [
        "q_res",  # encoder resolution [rad]; 0: q read exactly
        "p_res",  # task-sensor resolution [m] of the end-effector position; 0: exact
        "limited",  # bool: the applied torque saturates at +-limit per joint
        "limit",  # (3,) torque limit per joint [N m]
        "delay",  # int: the torque computed at t_k is applied from t_(k+delay) [control periods]
    ],
)

# Everything one run needs: what its controller senses and needs (``controllers.base.Needs``: task_sensor, nt,
# ns, n_state), the records above and ``ctl``, the parameter record of the run's own controller (declared with
# it, ``tsm_pipeline.controllers``).
Run = namedtuple("Run", ["needs", "model", "bounds", "diff", "ctl", "sim"])

# Measurement noise on the control grid: eta_q (K, 3), eta_e (K, task dim); (1, 3) zeros when off.
Noise = namedtuple("Noise", ["eta_q", "eta_e"])

def vec(x) -> tuple[float, ...]:
    """A vector of a record: a tuple of Python floats (from a list, tuple or array)."""
    return tuple(float(v) for v in x)


OK = 0
NONFINITE = 1
RUNAWAY = 2
STATUS_NAMES = {OK: "ok", NONFINITE: "diverged", RUNAWAY: "diverged"}
STATUS_REASONS = {NONFINITE: "non-finite state or torque", RUNAWAY: "joint speed above simulation.max_joint_speed"}
