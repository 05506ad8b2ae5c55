"""A URDF arm (``robot: {kind: urdf}``) exported by Pinocchio to the generic serial core (``model.chain.Chain``).

Pinocchio is imported here, lazily, at compile time only: the chain's constants (joint placements, axes, link
inertias, gravity, the end-effector frame's placement) are copied out of the ``pin.Model`` and the loop runs on
them (``model.serial``); Pinocchio is never in the loop.

- ``pinocchio_model(robot)``: the reduced ``pin.Model`` (``pin.buildModelFromUrdf``, then
  ``pin.buildReducedModel`` with ``robot.locked`` fixed at the posture's positions, read by
  ``pin.loadReferenceConfigurations`` from the SRDF, or at Pinocchio's neutral 0 without one) and the id of the
  end-effector frame; cached per process.
- ``chain_of(model, frame)``: the Chain of a serial Pinocchio model of revolute joints.
- ``urdf_chain(robot)``: the two together.
- ``estimated_chain(chain, placement_offsets, inertial_error)``: the chain the controllers know
  (``uncertainty.placement_offsets``, ``uncertainty.inertial_error``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..config.schemas import InertialError, UrdfArm
from ..config.urdf import require_pinocchio
from ..model.chain import Chain, serial_chain

_MODELS: dict[tuple, tuple[Any, int]] = {}


def _pin():
    require_pinocchio()
    import pinocchio

    return pinocchio


def _key(robot: UrdfArm) -> tuple:
    d = robot.description()
    return str(d.urdf), str(d.srdf), robot.locked, robot.posture_name, robot.frame


def pinocchio_model(robot: UrdfArm) -> tuple[Any, int]:
    """(the reduced pin.Model of the arm, the id of its end-effector frame), cached per process (module docstring)."""
    key = _key(robot)
    if key not in _MODELS:
        pin = _pin()
        desc = robot.description()
        full = pin.buildModelFromUrdf(str(desc.urdf))
        q_lock = pin.neutral(full)
        if robot.posture_name is not None:
            pin.loadReferenceConfigurations(full, str(desc.srdf), False)
            q_lock = full.referenceConfigurations[robot.posture_name].copy()
        model = pin.buildReducedModel(full, [full.getJointId(name) for name in robot.locked], q_lock)
        names = tuple(model.names[i] for i in range(1, model.njoints))
        if names != robot.joint_names:  # config.urdf and Pinocchio read the chain differently: say so
            raise ValueError(f"Pinocchio reads the joints of {desc.urdf} as {names}, config.urdf as "
                             f"{robot.joint_names}")
        _MODELS[key] = model, model.getFrameId(robot.frame)
    return _MODELS[key]


def joint_axis(joint) -> np.ndarray:
    """A revolute joint's axis in its own frame, from Pinocchio's joint model (RX, RY, RZ or revolute unaligned)."""
    name = joint.shortname()
    if name == "JointModelRevoluteUnaligned":
        return np.array(joint.extract().axis, dtype=float)
    if name in ("JointModelRX", "JointModelRY", "JointModelRZ"):
        return np.eye(3)["XYZ".index(name[-1])]
    raise ValueError(f"a {name} joint is not a revolute joint of the generic core (lock it: robot.lock)")


def chain_of(model, frame: int) -> Chain:
    """The Chain of a serial pin.Model of revolute joints, its end effector at the frame ``frame``.

    Joint i's placement in its parent (``jointPlacements``), its axis, link i's inertia (``inertias``: mass, centre
    of mass and rotational inertia about it, the locked links merged into their parent's by ``buildReducedModel``),
    ``gravity.linear``, and the frame's placement in its joint, which must be the last one.
    """
    joints = range(1, model.njoints)
    if list(model.parents)[1:] != list(range(model.njoints - 1)):
        raise ValueError(f"the model is not a serial chain (parents {list(model.parents)[1:]})")
    if model.frames[frame].parentJoint != model.njoints - 1:
        raise ValueError(f"the frame {model.frames[frame].name} does not move with the last joint")
    return serial_chain([model.jointPlacements[i] for i in joints], [joint_axis(model.joints[i]) for i in joints],
                        [model.inertias[i] for i in joints], model.gravity.linear, model.frames[frame].placement)


def urdf_chain(robot: UrdfArm) -> Chain:
    """The true chain of a URDF arm (``pinocchio_model``, ``chain_of``)."""
    return chain_of(*pinocchio_model(robot))


def estimated_chain(chain: Chain, placement_offsets=None, inertial_error: InertialError | None = None) -> Chain:
    """The chain with each joint's placement translation offset by ``placement_offsets`` (3 n, joint 1 first) [m],
    and link i's mass, centre of mass and rotational inertia times (1 + e) of ``inertial_error``; exact where null."""
    n = chain.n
    p = chain.joint_p + (0.0 if placement_offsets is None else np.asarray(placement_offsets, float).reshape(n, 3))
    mass, com, inertia = chain.mass, chain.com, chain.inertia
    if inertial_error is not None:
        e = {k: np.zeros(n) if getattr(inertial_error, k) is None else np.asarray(getattr(inertial_error, k), float)
             for k in ("mass", "com", "inertia")}
        mass, com, inertia = mass * (1 + e["mass"]), com * (1 + e["com"])[:, None], inertia * (1 + e["inertia"])[
            :, None, None]
    bodies = [(mass[i], com[i], inertia[i]) for i in range(n)]
    return serial_chain(list(zip(chain.joint_R, p, strict=True)), chain.axis, bodies, chain.gravity,
                        (chain.ee_R, chain.ee_p))
