"""``sim.arm.ChainArm``: any chain of the generic core as a ``SerialArm`` (issues 21 and 22), by its oracles.

For n = 3 with the paper arm's physical parameters it is ``PaperArm`` (forward kinematics, Jacobian, torque with the
exact and the smoothed sign) to 1e-12 at 100 random states; for a planar 5R and for the Panda its torque is the
compiled core's inverse dynamics (``model.serial``'s RNEA) plus its friction (2.3), and for the Panda Pinocchio's own
``pin.rnea`` on the model it builds from the same URDF, to 1e-10; its position and Jacobian are the core's.
"""

from __future__ import annotations

import numpy as np
import pytest

from tsm_pipeline.config.schemas import RunConfig
from tsm_pipeline.model import serial as se
from tsm_pipeline.sim.arm import ChainArm, PaperArm

PHYSICAL = {"kind": "physical", "masses": [3.0, 2.5, 1.5], "com": [0.2, 0.18, 0.15], "inertias": [0.04, 0.027, 0.011]}
PLANAR_5R = {"kind": "planar", "links": [{"length": 0.18 + 0.01 * i, "mass": 1.0 - 0.1 * i, "com": 0.09,
                                          "inertia": 0.01 + 0.002 * i} for i in range(5)]}
PANDA = {"kind": "urdf", "model": "panda"}
FRICTION = {"uncertainty": {"friction": {"d0": 1.5, "d1": 2.0, "d2": 4.0, "d3": 1.0, "d4": 0.3}}}
TOL = 1e-10


def states(rng, n, count=100, q_range=np.pi, qd_range=3.0, qdd_range=20.0):
    return (rng.uniform(-q_range, q_range, (count, n)), rng.uniform(-qd_range, qd_range, (count, n)),
            rng.uniform(-qdd_range, qdd_range, (count, n)))


def core_errors(arm: ChainArm, q, qd, qdd) -> dict[str, float]:
    """max |ChainArm - the compiled core| of the position, the Jacobian (relative to 1 m) and the torque relative to
    max(1, |tau|) over the states."""
    v = arm.torque(q, qd, qdd)
    pe, j = arm.forward(q), arm.jacobian(q)
    err = dict.fromkeys(("position", "jacobian", "torque"), 0.0)
    for k in range(q.shape[0]):
        ref = se.inverse_dynamics(arm.chain, q[k], qd[k], qdd[k]) + se.friction_torque(q[k], qd[k], arm.d, arm.q_init)
        J, _, _ = se.jacobians(arm.chain, q[k], np.zeros(arm.n))
        err["position"] = max(err["position"], np.abs(pe[k] - se.frames(arm.chain, q[k])[3][:arm.m]).max())
        err["jacobian"] = max(err["jacobian"], np.abs(j[k] - J[:arm.m]).max())
        err["torque"] = max(err["torque"], np.abs(v[k] - ref).max() / max(1.0, np.abs(ref).max()))
    return err


def test_for_the_papers_arm_it_is_paper_arm():
    cfg = RunConfig.model_validate({"robot": {"dynamics": PHYSICAL}, **FRICTION})
    ours, ref = ChainArm.from_config(cfg), PaperArm.from_config(cfg)
    assert (ours.n, ours.m) == (ref.n, ref.m) == (3, 2)
    q, qd, qdd = states(np.random.default_rng(21), 3)
    assert np.abs(ours.forward(q) - ref.forward(q)).max() <= 1e-12
    assert np.abs(ours.jacobian(q) - ref.jacobian(q)).max() <= 1e-12
    for smooth in (0.0, 0.05):
        a, b = ours.torque(q, qd, qdd, smooth), ref.torque(q, qd, qdd, smooth)
        assert np.abs(a - b).max() <= 1e-12 * max(1.0, np.abs(b).max()), smooth
    # the smoothed sign is the exact one far from qd = 0, the friction's d2 + d3 exp(...) at rest otherwise
    zero = np.zeros_like(qd)
    assert np.allclose(ours.torque(q, zero, qdd, 0.05), ref.torque(q, zero, qdd), atol=1e-12)


def test_for_a_planar_5r_it_is_the_compiled_cores_rnea_and_friction():
    cfg = RunConfig.model_validate({"robot": PLANAR_5R, **FRICTION})
    arm = ChainArm.from_config(cfg)
    assert (arm.n, arm.m) == (5, 2)
    err = core_errors(arm, *states(np.random.default_rng(5), 5))
    assert max(err.values()) <= TOL, err


def test_for_a_random_spatial_chain_it_is_the_compiled_cores_rnea_and_pinocchios():
    """Unaligned axes, rotated placements, gravity off the axes (``tests/pin_chains.pin_spatial``)."""
    pin = pytest.importorskip("pinocchio")
    from pin_chains import chain_from_pinocchio, pin_spatial

    from tsm_pipeline.model.chain import RX, RY, RZ, UNALIGNED

    rng = np.random.default_rng(7)
    model, tip = pin_spatial(rng, [RZ, RY, UNALIGNED, RX, RZ, UNALIGNED])
    chain = chain_from_pinocchio(model, tip)
    arm = ChainArm(chain=chain, d=np.abs(rng.normal(size=(5, chain.n))), q_init=rng.normal(size=chain.n), m=3)
    q, qd, qdd = states(rng, chain.n)
    err = core_errors(arm, q, qd, qdd)
    assert max(err.values()) <= TOL, err
    pdata, v, D = model.createData(), arm.torque(q, qd, qdd), arm.friction(q, qd)
    ref = np.array([pin.rnea(model, pdata, q[k], qd[k], qdd[k]) for k in range(q.shape[0])]) + D
    assert np.abs(v - ref).max() <= TOL * max(1.0, np.abs(ref).max())


def test_for_the_panda_it_is_the_compiled_cores_rnea_and_pinocchios():
    pin = pytest.importorskip("pinocchio")
    from test_urdf import reference  # skips without example-robot-data

    cfg = RunConfig.model_validate({"robot": PANDA, **FRICTION})
    arm = ChainArm.from_config(cfg)
    assert (arm.n, arm.m) == (7, 3)
    model, frame = reference()  # Pinocchio's own reduced Panda (fingers locked), built from the file
    pdata = model.createData()
    rng = np.random.default_rng(22)
    count = 100
    q = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit, (count, 7))
    qd = rng.uniform(-model.velocityLimit, model.velocityLimit, (count, 7))
    qdd = rng.uniform(-20.0, 20.0, (count, 7))
    err = core_errors(arm, q, qd, qdd)
    assert max(err.values()) <= TOL, err
    v, pe, j = arm.torque(q, qd, qdd), arm.forward(q), arm.jacobian(q)
    for k in range(count):
        ref = pin.rnea(model, pdata, q[k], qd[k], qdd[k]) + arm.friction(q[k:k + 1], qd[k:k + 1])[0]
        assert np.abs(v[k] - ref).max() <= TOL * max(1.0, np.abs(ref).max())
        pin.framesForwardKinematics(model, pdata, q[k])
        assert np.abs(pe[k] - pdata.oMf[frame].translation).max() <= TOL
        J = pin.computeFrameJacobian(model, pdata, q[k], frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        assert np.abs(j[k] - J[:3]).max() <= TOL


def test_another_task_is_refused():
    planar = {"kind": "planar", "links": PLANAR_5R["links"][:4]}
    with pytest.raises(ValueError, match="position"):
        ChainArm.from_config({"robot": planar, "task": {"kind": "pose"}})
