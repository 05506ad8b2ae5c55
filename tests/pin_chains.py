"""Random spatial chains built in Pinocchio and exported to the generic core (shared by the tests that need them)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from tsm_pipeline.model.chain import RX, RY, RZ, UNALIGNED, serial_chain


def random_rotation(rng):
    return pin.Quaternion(*rng.normal(size=4)).normalized().toRotationMatrix()


def random_inertia(rng):
    """A physical rotational inertia about the centre of mass: a box of random sides, randomly turned."""
    m = rng.uniform(0.5, 5.0)
    a, b, c = rng.uniform(0.02, 0.3, 3)
    R = random_rotation(rng)
    return m, R @ np.diag([b * b + c * c, a * a + c * c, a * a + b * b]) * m / 12.0 @ R.T


JOINTS = {RX: pin.JointModelRX, RY: pin.JointModelRY, RZ: pin.JointModelRZ}


def pin_spatial(rng, kinds):
    """A random spatial chain in Pinocchio: random placements and inertias, joints of the given kinds."""
    model = pin.Model()
    parent = 0
    for i, kind in enumerate(kinds):
        if kind == UNALIGNED:
            axis = rng.normal(size=3)
            joint = pin.JointModelRevoluteUnaligned(axis / np.linalg.norm(axis))
        else:
            joint = JOINTS[kind]()
        placement = pin.SE3(random_rotation(rng) if i % 3 else np.eye(3), rng.uniform(-0.3, 0.3, 3))
        jid = model.addJoint(parent, joint, placement, f"joint{i + 1}")
        m, Ic = random_inertia(rng)
        model.appendBodyToJoint(jid, pin.Inertia(m, rng.uniform(-0.15, 0.15, 3), Ic), pin.SE3.Identity())
        parent = jid
    tip = model.addFrame(pin.Frame("tip", parent, pin.SE3(random_rotation(rng), rng.uniform(-0.2, 0.2, 3)),
                                   pin.FrameType.OP_FRAME))
    model.gravity.linear = rng.normal(size=3) * 4.0
    return model, tip


def _axis(joint) -> np.ndarray:
    """A revolute joint's axis, from Pinocchio's joint model."""
    name = joint.shortname()
    if name == "JointModelRevoluteUnaligned":
        return np.array(joint.extract().axis)
    return np.eye(3)["XYZ".index(name[-1])]  # JointModelRX, RY, RZ


def chain_from_pinocchio(model, tip):
    """Our Chain from exactly what a pin.Model holds (the export the URDF issue needs)."""
    joints = range(1, model.njoints)
    return serial_chain([model.jointPlacements[i] for i in joints], [_axis(model.joints[i]) for i in joints],
                        [model.inertias[i] for i in joints], model.gravity.linear, model.frames[tip].placement)
