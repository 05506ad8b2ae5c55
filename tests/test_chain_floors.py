"""The least-torque floors of arms other than the paper's 3R (``sim.torque_floors`` on ``sim.arm.ChainArm``, issues
21 and 22): their constraint sets, and on a planar 4R along the paper's circle at a coarse level that the floor
motion tracks p_d and that short simulated runs of the same setting need at least its torque.
"""

from __future__ import annotations

import numpy as np
import pytest

import tsm_pipeline as tp
from tsm_pipeline.config.schemas import RunConfig
from tsm_pipeline.sim import least_torque as lt
from tsm_pipeline.sim import torque_floors as tf

N = 4
LINKS = [{"length": 0.9 / N, "mass": 4.0 / N, "com": 0.45 / N, "inertia": 0.02 / N} for _ in range(N)]
# the paper's circle; a short horizon, the torque window after the controllers' transient and inside the error
# window, so that a run within the tolerance tracks over the whole torque window (the floors bound exact trackers)
SHORT = {"robot": {"kind": "planar", "links": LINKS}, "simulation": {"t_final": 4.0},
         "evaluation": {"torque_window": [2.0, 4.0], "error_window": [2.0, 4.0]}, "uncertainty": {"bounds": {}}}


def test_a_planar_arm_gets_kinematics_range_and_speed():
    cfg = RunConfig.model_validate(SHORT)
    assert tf.set_keys(cfg) == ("kinematics", "range", "speed") and tf.set_keys(RunConfig()) == tf.SET_KEYS
    a, c, d = (tf.constraints(cfg, k) for k in tf.set_keys(cfg))
    assert a.q_lower is None and a.q_upper is None and a.qd_max is None
    assert np.array_equal(c.q_upper, np.full(N, tf.JOINT_LIMIT)) and np.array_equal(c.q_lower, -c.q_upper)
    assert c.qd_max is None and np.array_equal(d.qd_max, np.full(N, tf.SPEED_LIMIT))
    with pytest.raises(ValueError, match="elbow"):
        tf.constraints(cfg, "elbow")


def test_the_papers_sets_are_unchanged():
    """The paper's 3R keeps its four sets, as the stored study (report/least_torque_paper.json) has them."""
    b, c, d = (tf.constraints(RunConfig(), k) for k in ("elbow", "range", "speed"))
    assert b.q_lower.tolist() == [-np.inf, tf.ELBOW_MARGIN, -np.inf] and b.q_upper.tolist() == [np.inf] * 3
    assert c.q_lower.tolist() == [-tf.JOINT_LIMIT, tf.ELBOW_MARGIN, -tf.JOINT_LIMIT]
    assert d.qd_max.tolist() == [tf.SPEED_LIMIT] * 3


def test_a_urdf_arm_gets_its_urdf_limits():
    pytest.importorskip("pinocchio")
    from tsm_pipeline.config import urdf as urdf_info

    try:
        urdf_info.packaged_files("panda")
    except urdf_info.MissingExtra:
        pytest.skip("the Panda needs example-robot-data (the extra [robots])")
    cfg = RunConfig.model_validate({"robot": {"kind": "urdf", "model": "panda"}})
    lower, upper = cfg.robot.position_limits
    c, d = tf.constraints(cfg, "range"), tf.constraints(cfg, "speed")
    assert c.q_lower.tolist() == list(lower) and c.q_upper.tolist() == list(upper) and c.qd_max is None
    assert d.qd_max.tolist() == list(cfg.robot.velocity_limits) and d.q_upper.tolist() == list(upper)
    assert tf.path_target(cfg)(np.array([0.0, 0.5])).shape == (2, 3)


def test_on_a_planar_4r_the_floor_tracks_and_bounds_the_runs():
    """Floors (a) and (d) on 16 -> 32 intervals (h = 62.5 ms on the 2 s window) track p_d exactly on their
    collocation points and to 0.5 mm between them, stay inside their sets, are nested on the coarse level in the
    minimised (smoothed) reading ((a) starts from (d)'s coarse optimum too) and on the finest in the exact one
    (refined apart, (a)'s own search ends above (d) here, 7.92 against 7.77, and (d)'s motion, inside (a), is then
    (a)'s floor), lie
    below the A-optimal tracker and below every short run of the setting that tracks within the tolerance."""
    cfg = RunConfig.model_validate(SHORT)
    fls = tf.floors(cfg, (16, 32), keys=("kinematics", "speed"))
    assert [(fl.key, fl.reading) for fl in fls] == [(k, r) for k in ("kinematics", "speed") for r in lt.READINGS]
    arm, target = tf.arm_of(cfg), tf.path_target(cfg)
    for fl in fls:
        tr = fl.best
        s = lt.greville(tr.motion.knots, tr.motion.degree)
        assert np.abs(arm.forward(tr.motion(s)) - target(s)).max() < 1e-9
        assert tr.task_error < 5e-4
        assert tf.constraints(cfg, fl.key).holds(tr.motion(tr.t), tr.motion(tr.t, 1), slack=1e-9)
    floor = {(fl.key, fl.reading): fl.best for fl in fls}
    coarse = {(fl.key, fl.reading): fl.levels[0] for fl in fls}
    for reading in lt.READINGS:  # on the coarse level (a) also starts from (d)'s optimum and descends from it
        assert coarse[("kinematics", reading)].smoothed <= coarse[("speed", reading)].smoothed * (1 + 1e-9)
        assert floor[("kinematics", reading)].value <= floor[("speed", reading)].value
    from tsm_pipeline.sim.serial_floor import serial_floor_metrics

    aopt = serial_floor_metrics(cfg, tuple(cfg.evaluation.torque_window))
    assert floor[("kinematics", "l2")].l2 <= aopt["floor_torque_norm_l2"]
    assert floor[("kinematics", "integral")].integral <= aopt["floor_torque_norm_integral"]
    tracking = 0
    for controller in ({"kind": "jt_pd"}, {"kind": "osc"}):
        m = tp.simulate({**SHORT, "controller": controller}).metrics()
        if m["max_abs_ee"] > 1e-3:  # osc misses by 2.2 mm here and needs less than floor (a): not a tracker
            continue
        tracking += 1
        assert m["torque_norm_l2"] >= floor[("kinematics", "l2")].l2, controller
        assert m["torque_norm_integral"] >= floor[("kinematics", "integral")].integral, controller
    assert tracking >= 1  # jt_pd tracks to 7.6e-4 m


@pytest.mark.slow
def test_the_report_computes_and_verifies_a_chains_floors_when_asked(monkeypatch, tmp_path):
    """``report.floors.setting_floors`` with ``--compute-floors`` on the 4R (one coarse level here): the three sets'
    records, each re-evaluated by ChainArm (inside its set, on p_d), the A-optimal tracker's figure from
    ``serial_floor``, cached on disk and read back without computing."""
    from tsm_pipeline.report import floors

    monkeypatch.setattr(floors, "FALLBACK_LEVELS", (16,))
    monkeypatch.setattr(floors, "_MEMO", {})
    cfg = RunConfig.model_validate(SHORT)
    assert floors.setting_floors(cfg, tmp_path) is None  # not asked: nothing is optimised
    fl = floors.setting_floors(cfg, tmp_path, compute=True)
    assert {(r["set"], r["reading"]) for r in fl.records} == {(k, r) for k in tf.CHAIN_SET_KEYS for r in lt.READINGS}
    assert all(r["check"]["inside"] and r["check"]["task_error"] < 2e-3 for r in fl.records)
    assert fl.figure["a-optimal/q"].shape[1] == N and "s of CPU once" in fl.origin
    monkeypatch.setattr(floors, "_MEMO", {})
    again = floors.setting_floors(cfg, tmp_path)  # from the disk cache
    assert again is not None and again.records == fl.records
