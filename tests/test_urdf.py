"""A real redundant arm from its URDF (issue 22): the Franka Panda of example-robot-data on the generic core.

The oracle is Pinocchio itself, building the same file on its own: M (crba), C qd and G (rnea), the end-effector's
frame Jacobian and its classical acceleration (J-dot qd), forward dynamics (aba) at 100 random states within the
joint limits, to 1e-10; the limits are the URDF's, read by both readers; locking joints gives the reduced model's
chain; without the extra [robots] a spec fails with one error that names it.
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from tsm_pipeline.config import urdf as urdf_info
from tsm_pipeline.config.identity import run_id
from tsm_pipeline.config.schemas import RunConfig, UrdfArm
from tsm_pipeline.model import serial as se
from tsm_pipeline.model.chain import chain_data

pin = pytest.importorskip("pinocchio", reason="robot: {kind: urdf} needs the extra [robots]: pip install "
                          "'tsm-pipeline[robots]' (Pinocchio)")
try:
    URDF, SRDF = urdf_info.packaged_files("panda")
except urdf_info.MissingExtra:
    pytest.skip("robot: {kind: urdf} needs the extra [robots]: pip install 'tsm-pipeline[robots]' "
                "(example-robot-data)", allow_module_level=True)

from tsm_pipeline.sim.urdf_chain import estimated_chain, pinocchio_model, urdf_chain  # noqa: E402

PANDA = {"kind": "urdf", "model": "panda"}
FINGERS = ("panda_finger_joint1", "panda_finger_joint2")
ARM = tuple(f"panda_joint{i}" for i in range(1, 8))
TOL = 1e-10


def reference(lock=FINGERS, frame="panda_hand_tcp"):
    """Pinocchio's own reduced Panda, built here from the file: the oracle model and its end-effector frame id."""
    full = pin.buildModelFromUrdf(str(URDF))
    pin.loadReferenceConfigurations(full, str(SRDF), False)
    model = pin.buildReducedModel(full, [full.getJointId(j) for j in lock], full.referenceConfigurations["default"])
    return model, model.getFrameId(frame)


def random_states(model, rng, count=100):
    """q uniform within the position limits, qd within the velocity limits, a torque within the effort limits."""
    lo, hi, v, tau = model.lowerPositionLimit, model.upperPositionLimit, model.velocityLimit, model.effortLimit
    for _ in range(count):
        yield rng.uniform(lo, hi), rng.uniform(-v, v), rng.uniform(-tau, tau)


def pinocchio_errors(chain, model, frame, seed=22):
    """max |ours - Pinocchio's| of M, C qd, G, J, J-dot qd and qdd (relative to max(1, |qdd|): the wrist's small
    inertias under the random torques give accelerations of up to 1e4 rad/s^2) over 100 random states."""
    data, pdata, n = chain_data(chain), model.createData(), chain.n
    err = dict.fromkeys(("M", "Cqd", "G", "J", "Jdot_qd", "qdd"), 0.0)
    d0 = np.zeros((5, n))
    for q, qd, tau in random_states(model, np.random.default_rng(seed)):
        M = pin.crba(model, pdata, q)
        M = np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle
        G = pin.computeGeneralizedGravity(model, pdata, q)
        Cqd = pin.rnea(model, pdata, q, qd, np.zeros(n)) - G
        pin.forwardKinematics(model, pdata, q, qd, np.zeros(n))
        pin.updateFramePlacements(model, pdata)
        acc = pin.getFrameClassicalAcceleration(model, pdata, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        J = pin.computeFrameJacobian(model, pdata, q, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        qdd = pin.aba(model, pdata, q, qd, tau)
        se.crba_into(chain, data, q)
        err["M"] = max(err["M"], np.abs(data.M - M).max())
        se.rnea_into(chain, data, q, np.zeros(n), np.zeros(n), 1.0)
        err["G"] = max(err["G"], np.abs(data.tau - G).max())
        se.rnea_into(chain, data, q, qd, np.zeros(n), 0.0)
        err["Cqd"] = max(err["Cqd"], np.abs(data.tau - Cqd).max())
        se.kinematics_into(chain, data, q, qd)
        err["J"] = max(err["J"], np.abs(data.J - J).max())
        err["Jdot_qd"] = max(err["Jdot_qd"], np.abs(data.a_ee - np.concatenate([acc.linear, acc.angular])).max())
        ours = np.zeros(n)
        se.forward_dynamics_into(chain, data, q, qd, tau, d0, q, ours)
        err["qdd"] = max(err["qdd"], np.abs(ours - qdd).max() / max(1.0, np.abs(qdd).max()))  # up to 1e4 rad/s^2
    return err


# --- the model ------------------------------------------------------------------------------------------


def test_the_panda_is_a_seven_joint_arm_at_the_srdf_posture():
    robot = RunConfig.model_validate({"robot": PANDA}).robot
    assert robot.n == 7 and robot.joint_names == ARM and robot.locked == FINGERS and robot.frame == "panda_hand_tcp"
    full = pin.buildModelFromUrdf(str(URDF))
    pin.loadReferenceConfigurations(full, str(SRDF), False)
    default = full.referenceConfigurations["default"]
    assert robot.q_init == tuple(default[:7]) == (0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398)
    assert robot.qd_init == (0.0,) * 7


def test_the_exported_chain_agrees_with_pinocchio_at_100_states_within_the_limits():
    """M, C qd, G, J, J-dot qd of the tool centre point and forward dynamics (aba) within 1e-10."""
    chain = urdf_chain(UrdfArm(**PANDA))
    model, frame = reference()
    err = pinocchio_errors(chain, model, frame)
    assert max(err.values()) < TOL, err


def test_the_limits_are_the_urdfs():
    robot = UrdfArm(**PANDA)
    lower, upper = robot.position_limits
    assert (lower[3], upper[3]) == (-3.0718, -0.0698)  # joint 4
    assert robot.torque_limits == (87.0,) * 4 + (12.0,) * 3
    assert robot.velocity_limits == (2.175,) * 4 + (2.61,) * 3
    model, _ = reference()  # Pinocchio's reading of the same <limit> elements
    for ours, theirs in ((lower, model.lowerPositionLimit), (upper, model.upperPositionLimit),
                         (robot.velocity_limits, model.velocityLimit), (robot.torque_limits, model.effortLimit)):
        assert np.array_equal(ours, theirs)
    hw = RunConfig.model_validate({"robot": PANDA, "hardware": {"torque_limit": "urdf"}}).hardware
    assert hw.torque_limits(robot) == robot.torque_limits


def test_locking_fixes_joints_and_keeps_their_links():
    """The fingers' masses ride on link 7; locking joint 7 too leaves the 6-joint chain of Pinocchio's reduction."""
    full = pin.buildModelFromUrdf(str(URDF))
    chain = urdf_chain(UrdfArm(**PANDA))
    assert chain.n == 7 and np.isclose(chain.mass.sum(), sum(full.inertias[i].mass for i in range(1, full.njoints)))
    six = UrdfArm(**PANDA, lock=(*FINGERS, "panda_joint7"))
    assert six.n == 6 and six.joint_names == ARM[:6]
    err = pinocchio_errors(urdf_chain(six), *reference((*FINGERS, "panda_joint7")), seed=6)
    assert max(err.values()) < TOL, err
    assert urdf_chain(six).ee_p.tolist() != chain.ee_p.tolist()  # the frame now hangs from joint 6


def test_the_model_is_pinocchios_reduction_at_the_reference_posture():
    model, frame = pinocchio_model(UrdfArm(**PANDA))
    ref, ref_frame = reference()
    assert frame == ref_frame and model.nq == ref.nq == 7
    for i in range(1, model.njoints):
        assert np.allclose(model.inertias[i].toDynamicParameters(), ref.inertias[i].toDynamicParameters(), atol=0)


def test_the_stdlib_reader_and_pinocchio_read_the_same_joints():
    desc = urdf_info.describe(URDF, SRDF)
    full = pin.buildModelFromUrdf(str(URDF))
    assert [j.name for j in desc.moving()] == [full.names[i] for i in range(1, full.njoints)]
    assert np.array_equal([j.effort for j in desc.moving()], full.effortLimit)
    assert desc.end_effector == "panda_hand_tcp" and set(desc.postures) == {"default"}


# --- estimates -----------------------------------------------------------------------------------------


def test_placement_offsets_move_the_joints_of_the_estimated_chain():
    """The estimate of Pinocchio's model with its joint placements translated by the same offsets."""
    chain = urdf_chain(UrdfArm(**PANDA))
    offsets = np.random.default_rng(3).uniform(-0.003, 0.003, 21)
    hat = estimated_chain(chain, offsets)
    model, frame = reference()
    for i in range(1, model.njoints):
        model.jointPlacements[i].translation = model.jointPlacements[i].translation + offsets[3 * (i - 1):3 * i]
    pdata = model.createData()
    for q, qd, _ in random_states(model, np.random.default_rng(4), 10):
        J, _, _ = se.jacobians(hat, q, qd)
        assert np.abs(J - pin.computeFrameJacobian(model, pdata, q, frame,
                                                   pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)).max() < TOL
    assert np.array_equal(estimated_chain(chain, np.zeros(21)).joint_p, chain.joint_p)


def test_an_inertial_error_scales_the_links():
    """Every link's mass and inertia off by the same e (centres of mass exact): M_hat = (1 + e) M exactly."""
    from tsm_pipeline.config.schemas import InertialError

    chain = urdf_chain(UrdfArm(**PANDA))
    e = 0.2
    hat = estimated_chain(chain, None, InertialError(mass=(e,) * 7, com=(0.0,) * 7, inertia=(e,) * 7))
    q = np.array(UrdfArm(**PANDA).q_init)
    M_hat, M = se.mass_matrix(hat, q), se.mass_matrix(chain, q)
    assert np.abs(M_hat - (1 + e) * M).max() < 1e-14 * np.abs(M).max()
    com = estimated_chain(chain, None, InertialError(mass=(0.0,) * 7, com=(0.1,) * 7, inertia=(0.0,) * 7))
    assert np.allclose(com.com, 1.1 * chain.com) and np.array_equal(com.inertia, chain.inertia)


def test_a_urdf_arms_estimates_default_to_exact_and_can_be_sampled_paired():
    from tsm_pipeline.pipeline.study import Study

    cfg = RunConfig.model_validate({"robot": PANDA})
    assert cfg.uncertainty.placement_offsets == (0.0,) * 21 and cfg.uncertainty.inertial_error.mass == (0.0,) * 7
    assert cfg.objective.K_A == (0.05,) * 7
    assert RunConfig(robot=UrdfArm(**PANDA)) == cfg  # the defaults follow n from a section as from a dict
    cases = {"tsm": {}, "tsm_objective_off": {"controller": {"objective": False}}}
    study = Study(name="mc", seed=5, base={"robot": {**PANDA, "friction": [{}] * 7}}, cases=cases, sample={
        "n": 3, "fields": {
            "uncertainty.placement_offsets": {"uniform": [-0.002, 0.002]},
            "uncertainty.inertial_error.mass": {"uniform": [-0.2, 0.2]},
            "robot.friction[2].d2": {"uniform": [4.0, 6.0]}}})
    runs = study.expand()
    by_sample: dict[int, set] = {}
    for r in runs:
        u = r.config.uncertainty
        assert np.abs(u.placement_offsets).max() <= 0.002 and 0 < np.abs(u.placement_offsets).min()
        assert np.abs(u.inertial_error.mass).max() <= 0.2 and u.inertial_error.com == (0.0,) * 7
        by_sample.setdefault(r.replicate, set()).add((u.placement_offsets, u.inertial_error.mass,
                                                      r.config.robot.friction[2].d2))
    assert len(by_sample) == 3 and all(len(v) == 1 for v in by_sample.values())  # paired across the cases
    assert len({next(iter(v)) for v in by_sample.values()}) == 3


# --- the spec ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("robot, message", [
    ({"kind": "urdf"}, "exactly one of them"),
    ({**PANDA, "path": str(URDF)}, "exactly one of them"),
    ({**PANDA, "lock": ["panda_joint9"]}, "robot.lock names ['panda_joint9'], not moving joints of panda"),
    ({**PANDA, "lock": []}, "panda_finger_joint1 of panda is prismatic"),
    ({**PANDA, "q0": [0.0] * 7}, "puts joint panda_joint4 at 0 rad, outside its limits [-3.0718, -0.0698]"),
    ({**PANDA, "q0": [0.0] * 6}, "robot.q0 has 6 entries; this arm has n = 7 joints"),
    ({**PANDA, "ee_frame": "panda_link3"}, "does not move with the last joint of the chain (panda_joint7)"),
    ({**PANDA, "ee_frame": "gripper"}, "robot.ee_frame = 'gripper' is not a link or joint of panda"),
    ({**PANDA, "posture": "ready"}, "robot.posture = 'ready' is not a group state of the SRDF (default)"),
])
def test_a_bad_urdf_arm_is_refused_naming_the_field(robot, message):
    with pytest.raises(ValidationError) as err:
        RunConfig.model_validate({"robot": robot})
    assert message in str(err.value)


@pytest.mark.parametrize("extra, message", [
    ({"uncertainty": {"X_hat": [0.4, 0.3, 0.3]}}, "uncertainty.X_hat is the paper arm's estimate"),
    ({"objective": {"K_A": [0.05] * 3}}, "objective.K_A has 3 entries; this arm (panda_joint1, "),
    ({"uncertainty": {"placement_offsets": [0.0] * 7}}, "so it needs 3 n = 21"),
    ({"uncertainty": {"inertial_error": {"mass": [0.1] * 6}}}, "uncertainty.inertial_error.mass has 6 entries"),
])
def test_a_urdf_arms_estimates_follow_n(extra, message):
    with pytest.raises(ValidationError, match=message.replace("(", r"\(").replace(".", r"\.")):
        RunConfig.model_validate({"robot": PANDA, **extra})


def test_another_arm_refuses_a_urdf_arms_fields():
    with pytest.raises(ValidationError, match="uncertainty.placement_offsets is a URDF arm's estimate"):
        RunConfig.model_validate({"uncertainty": {"placement_offsets": [0.0] * 9}})
    with pytest.raises(ValidationError, match="hardware.torque_limit: urdf reads the limits of a URDF arm"):
        RunConfig.model_validate({"hardware": {"torque_limit": "urdf"}})


def test_a_file_is_a_urdf_arm_too(tmp_path):
    """robot.path with its SRDF: the same arm as the packaged model (another id); a copy without an SRDF starts
    mid-range."""
    by_file = RunConfig.model_validate({"robot": {"kind": "urdf", "path": str(URDF), "srdf": str(SRDF),
                                                  "lock": list(FINGERS), "ee_frame": "panda_hand_tcp"}})
    packaged = RunConfig.model_validate({"robot": PANDA})
    assert by_file.robot.q_init == packaged.robot.q_init and run_id(by_file) != run_id(packaged)
    assert np.array_equal(urdf_chain(by_file.robot).joint_p, urdf_chain(packaged.robot).joint_p)
    copy = tmp_path / "arm.urdf"
    copy.write_text(URDF.read_text())
    bare = UrdfArm(kind="urdf", path=str(copy), lock=FINGERS)
    lower, upper = bare.position_limits
    assert bare.q_init == tuple(0.5 * (np.array(lower) + np.array(upper))) and bare.frame == "panda_link7"


def test_a_urdf_arms_fields_each_change_the_run_id():
    base = run_id(RunConfig.model_validate({"robot": PANDA}))
    others = [{"lock": [*FINGERS, "panda_joint7"]}, {"ee_frame": "panda_hand"}, {"posture": "default"},
              {"q0": [0.0, -0.7, 0.0, -2.3, 0.0, 1.57, 0.78]}, {"qd0": [0.1] + [0.0] * 6},
              {"friction": [None, {"d2": 1.0}, None, None, None, None, None]}]
    ids = {run_id(RunConfig.model_validate({"robot": {**PANDA, **o}})) for o in others}
    assert len(ids) == len(others) and base not in ids


# --- without the extra ------------------------------------------------------------------------------------


def test_without_pinocchio_a_urdf_arm_names_the_extra(monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "pinocchio" else real(name, *a))
    with pytest.raises(ValidationError) as err:
        RunConfig.model_validate({"robot": PANDA})
    assert "pip install 'tsm-pipeline[robots]'" in str(err.value) and "Pinocchio" in str(err.value)
    RunConfig()  # the paper's arm needs no extra


def test_without_example_robot_data_the_packaged_model_names_the_extra(monkeypatch, tmp_path, capsys):
    from tsm_pipeline.cli import main

    def missing(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "distribution", missing)
    spec = tmp_path / "panda.yaml"
    spec.write_text("name: panda\nbase: {robot: {kind: urdf, model: panda}}\n")
    assert main(["validate", str(spec)]) == 2
    err = capsys.readouterr().err
    assert "example-robot-data" in err and "pip install 'tsm-pipeline[robots]'" in err and "Traceback" not in err


# --- the joint-limit margin ------------------------------------------------------------------------------


def test_the_joint_limit_margin_is_the_least_distance_to_a_limit_over_the_run():
    from tsm_pipeline.config.series import SERIES
    from tsm_pipeline.sim.result import SimulationResult

    cfg = RunConfig.model_validate({"robot": PANDA, "simulation": {"t_final": 0.002, "record_period": 0.001,
                                                                  "control_period": 0.001, "dt": 0.001},
                                    "evaluation": {"torque_window": [0, 0.002], "error_window": [0, 0.002]}})
    q = np.tile(cfg.robot.q_init, (3, 1))
    q[1, 3] = -0.1  # joint 4 comes within 0.0302 rad of its upper limit -0.0698
    q[2, 5] = -0.02  # joint 6 goes 0.0025 rad beyond its lower limit -0.0175
    widths = {"q": 7, "qd": 7, "v": 7, "v_cmd": 7, "e": 7, "e_hat": 7, "s": 7, "cum": 3}
    series = {s.name: np.zeros((3, widths[s.name])) if s.name in widths else np.zeros(3) for s in SERIES}
    series["t"], series["q"] = np.array([0.0, 0.001, 0.002]), q
    result = SimulationResult(cfg, series, "ok", None, 0.002, 0.0, 2)
    assert np.isclose(result.metrics()["joint_limit_margin"], -0.0025, rtol=0, atol=1e-15)
    result = SimulationResult(cfg, {k: v[:2] for k, v in series.items()}, "ok", None, 0.001, 0.0, 1)
    assert np.isclose(result.metrics()["joint_limit_margin"], 0.0302, rtol=0, atol=1e-15)
    assert "joint_limit_margin" not in SimulationResult(RunConfig(), {**series, "q": q[:, :3]}, "ok", None, 0.002,
                                                        0.0, 2).metrics()


def test_a_urdf_run_on_the_generic_core_carries_its_estimates_and_limits():
    """The controllers' chain has the offsets, the model-based controllers' chain the inertial error too, and
    hardware.torque_limit: urdf saturates at the URDF's effort limits."""
    from tsm_pipeline.sim.serial_run import serial_run_from_config

    offsets = [0.001 * (i % 3) for i in range(21)]
    spec = {"robot": PANDA, "controller": {"kind": "osc"}, "hardware": {"torque_limit": "urdf"},
            "uncertainty": {"placement_offsets": offsets, "inertial_error": {"mass": [0.2] * 7}}}
    run, cfg = serial_run_from_config(spec)
    assert np.allclose(run.chain_hat.joint_p - run.chain.joint_p, np.reshape(offsets, (7, 3)), rtol=0, atol=1e-15)
    assert np.allclose(run.chain_m.mass, 1.2 * run.chain.mass) and np.array_equal(run.chain_m.com, run.chain.com)
    assert run.hardware.limited and run.hardware.limit.tolist() == [87.0] * 4 + [12.0] * 3
    exact, _ = serial_run_from_config({**spec, "uncertainty": {}})
    assert np.array_equal(exact.chain_hat.joint_p, exact.chain.joint_p)
    assert np.array_equal(exact.chain_m.mass, exact.chain.mass)


def test_the_stdlib_forward_kinematics_is_pinocchios():
    """config.urdf places frames from the <origin> and <axis> elements alone: Pinocchio's oMf at random postures."""
    desc = urdf_info.describe(URDF, SRDF)
    full = pin.buildModelFromUrdf(str(URDF))
    data = full.createData()
    rng = np.random.default_rng(8)
    for _ in range(20):
        q = rng.uniform(full.lowerPositionLimit, full.upperPositionLimit)
        pin.framesForwardKinematics(full, data, q)
        positions = {full.names[i]: q[full.idx_qs[i]] for i in range(1, full.njoints)}
        for frame in ("panda_hand_tcp", "panda_leftfinger", "panda_link4", "panda_joint3"):
            ours = desc.frame_position(frame, positions)
            assert np.abs(ours - data.oMf[full.getFrameId(frame)].translation).max() < 1e-14, frame
    robot = UrdfArm(**PANDA)
    model, frame = pinocchio_model(robot)
    pdata = model.createData()
    pin.framesForwardKinematics(model, pdata, np.array(robot.q_init))
    assert np.abs(np.array(robot.start_position()) - pdata.oMf[frame].translation).max() < 1e-14


TREE = """<robot name="tree">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/>
  <joint name="zeta" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="alpha" type="{kind}"><parent link="base"/><child link="l2"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="mid" type="revolute"><parent link="l1"/><child link="l3"/><origin xyz="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="1" effort="1" velocity="1"/></joint>
</robot>"""


def test_a_branching_file_needs_its_other_branches_locked(tmp_path):
    """Pinocchio orders the root's children by joint name (alpha, zeta), as config.urdf reads them."""
    path = tmp_path / "tree.urdf"
    path.write_text(TREE.format(kind="revolute"))
    with pytest.raises(ValidationError, match=r"do not form a chain \(zeta hangs below the root, not below "
                                              r"\['alpha'\]\)"):
        UrdfArm(kind="urdf", path=str(path))
    arm = UrdfArm(kind="urdf", path=str(path), lock=("alpha",))
    assert arm.joint_names == ("zeta", "mid") and arm.frame == "l3" and arm.q_init == (0.0, -0.5)
    assert [j.name for j in urdf_info.describe(path).joints] == ["alpha", "zeta", "mid"]
    chain = urdf_chain(arm)
    assert chain.n == 2 and chain.joint_p[1].tolist() == [0.3, 0.0, 0.0] and chain.axis_kind.tolist() == [2, 1]
    path.write_text(TREE.format(kind="continuous"))
    with pytest.raises(ValidationError, match="joint alpha of tree is continuous; the generic core has revolute"):
        UrdfArm(kind="urdf", path=str(path), lock=("zeta",))


SHORT = {"simulation": {"t_final": 0.01}, "evaluation": {"torque_window": [0, 0.01], "error_window": [0, 0.01]}}


def test_the_runner_stores_the_joint_limit_margin_of_a_urdf_run():
    from tsm_pipeline.config.identity import run_id as compute_id
    from tsm_pipeline.pipeline.runner import execute_run
    from tsm_pipeline.sim.metrics import joint_limit_margin
    from tsm_pipeline.store.table import index_row

    cfg = RunConfig.model_validate({"robot": PANDA, "controller": {"kind": "tsm", "switching": "boundary_layer"},
                                    **SHORT})
    rec = execute_run(compute_id(cfg), cfg.model_dump(mode="json"), floor=False)
    assert rec["status"] == "ok", rec.get("error")
    margin = rec["metrics"]["joint_limit_margin"]
    assert margin == joint_limit_margin(rec["arrays"]["q"], *cfg.robot.position_limits)
    assert abs(margin - (-2.35619 + 3.0718)) < 0.01  # joint 4 near its start, 0.7156 rad above its lower limit
    assert index_row(rec, "shard")["metrics.joint_limit_margin"] == margin


@pytest.mark.slow
def test_a_short_closed_loop_is_the_pinocchio_driven_reference_loop():
    """Issue 22's closed-loop oracle: 0.05 s of the TSM law (3.13),(3.23) with the boundary layer on the Panda's lifted
    circle at dt = 1e-5 s, the compiled loop against a Python loop that calls the same law step by step
    (``control_step_into``: the sensor and the law) and integrates the plant with ``pin.aba`` (RK4, friction (2.3):
    ``pinocchio_steps`` of benchmarks/_panda.py): the joint trajectories agree to 1e-9 (7.8e-18 rad measured on
    2026-12-21)."""
    sys.path.append(str(Path(__file__).resolve().parents[1] / "benchmarks"))
    from _panda import pinocchio_steps  # the plant of bench_sim.py's Pinocchio row

    from tsm_pipeline.controllers.registry import declaration
    from tsm_pipeline.sim.serial_loop import control_step_into
    from tsm_pipeline.sim.serial_run import serial_run_from_config, serial_work, simulate_serial

    spec = {"robot": PANDA, "controller": {"kind": "tsm", "switching": "boundary_layer"},
            "simulation": {"t_final": 0.05, "record_period": 1e-5},
            "evaluation": {"torque_window": [0.0, 0.05], "error_window": [0.025, 0.05]}}
    run, cfg = serial_run_from_config(spec)
    compiled = simulate_serial(run)
    model, _ = pinocchio_model(cfg.robot)
    data = model.createData()
    step, work = declaration("tsm").serial_law(), serial_work(run)
    Tc = run.h * run.substeps
    x, xd = run.q_init.copy(), run.qd_init.copy()
    worst = 0.0
    for k in range(run.n_steps + 1):
        worst = max(worst, float(np.abs(compiled.recording.q[k] - x).max()))
        work.q[:], work.qd[:] = x, xd
        control_step_into(step, run, work, k * Tc)
        work.integral[:run.nt] += Tc * work.w[:run.nt]  # the loop's integral of w, after the law
        x, xd = pinocchio_steps(model, data, x, xd, work.v.copy(), run.d, run.q_init, run.h, run.substeps)
    assert compiled.status == "ok" and compiled.recording.q.shape[0] == run.n_steps + 1
    assert worst < 1e-9
