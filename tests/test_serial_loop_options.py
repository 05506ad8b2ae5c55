"""The options of the closed loop on the generic core against the closed form: measurement noise, the Levant
differentiators, the hardware effects and the baseline (4.5) (sim.serial_loop, control.zergeroglu.serial_law).

Oracle: for n = 3, the paper's arm given by its physical parameters (``dynamics: {kind: physical}``) run on the
generic core (``serial_run_from_config``, ``simulate_serial``) against the closed-form run (``tsm_pipeline.simulate``)
with the same option on, 2 s of the paper's setting:

- where the closed loop does not amplify roundoff, every whole-run metric to 1e-9 relative and the series (q, v, e,
  e_hat, s, v_cmd) to 1e-9 of their size: the noise of each kind (the same seed gives the same draws), each
  hardware effect, (4.5) in each of its forms and on the q differentiator, osc and jt_pd under noise, and the
  differentiators of the TSM controller by their smooth discretisations (implicit, semi-implicit, eigenvalue) on a
  plant without Coulomb friction from a moving start (``SMOOTH``);
- the paper's explicit Euler differentiator (3.29)-(3.30) chatters, and its closed loop amplifies roundoff to O(1):
  a 1-ulp change of q(0) moves the closed form's own torque norms by 4e-4 to 7e-4 and max |e^a| by 20 % over the
  9 s run (measured). There the generic run's metrics are checked against that spread.

The paper's arm keeps its closed form; a planar 5R arm runs the options too (their lengths follow n).
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

import tsm_pipeline as tp
from tsm_pipeline.sim.serial_run import serial_run_from_config, simulate_serial

PHYSICAL = {"kind": "physical", "masses": [3.0, 2.5, 1.5], "com": [0.2, 0.18, 0.15], "inertias": [0.04, 0.027, 0.011]}
T = 2.0
SHORT = {"simulation": {"t_final": T}, "evaluation": {"torque_window": [0.5, T], "error_window": [1.5, T]}}
BL = {"kind": "tsm", "switching": "boundary_layer"}  # (3.13), (3.23)
PAPER_DIFF = {**BL, "velocities": "differentiator"}  # (3.29)-(3.30)
# no Coulomb or Stribeck friction and a moving start: no sign(qd) of (2.3) at qd ~ 0 (test_serial_loop.py)
SMOOTH = {"uncertainty": {"friction": {"d2": 0.0, "d3": 0.0}}, "robot": {"qd0": [0.5, -0.3, 0.2]}}


def _merge(a: dict, b: dict) -> dict:
    out = dict(a)
    for k, v in b.items():
        out[k] = _merge(a[k], v) if isinstance(v, dict) and isinstance(a.get(k), dict) else v
    return out


def _differentiator(**options) -> dict:
    return _merge(SMOOTH, {"controller": {**PAPER_DIFF, "differentiator": options}})


CASES = {
    "noise white": {"controller": BL, "uncertainty": {"noise": {"kind": "white", "std": 1e-5}}},
    "noise wiener": {"controller": BL, "uncertainty": {"noise": {"kind": "wiener"}}},
    "noise literal, no objective": {"controller": {**BL, "objective": False},
                                    "uncertainty": {"noise": {"kind": "literal", "scale": 0.1}}},
    "torque limit": {"controller": BL, "hardware": {"torque_limit": [60.0, 40.0, 10.0]}},
    "delay": {"controller": BL, "hardware": {"delay": 2}},
    "encoder and task sensor": {"controller": BL, "hardware": {"encoder_resolution": 1e-5,
                                                               "task_sensor_resolution": 1e-5}},
    "implicit switching, delay": {"controller": {"kind": "tsm", "switching": "implicit"}, "hardware": {"delay": 1}},
    "differentiator implicit": _differentiator(discretization="implicit"),
    "differentiator semi-implicit": _differentiator(discretization="semi_implicit"),
    "differentiator eigenvalue": _differentiator(discretization="eigenvalue"),
    "differentiator estimated, zero init": _differentiator(discretization="implicit", positions="estimated",
                                                           init="zero"),
    "(4.5)": {"controller": {"kind": "zergeroglu"}},
    "(4.5) estimated kinematics, implicit v_R": {"controller": {"kind": "zergeroglu", "kinematics": "estimated",
                                                                "robust_term": "implicit"}},
    "(4.5) with (3.27), noise, hardware": {
        "controller": {"kind": "zergeroglu", "velocities": "differentiator"},
        "uncertainty": {"noise": {"kind": "white", "std": 1e-6}},
        "hardware": {"torque_limit": [80.0, 60.0, 20.0], "delay": 1, "encoder_resolution": 1e-6}},
    "(4.5), torque limit, encoder": {"controller": {"kind": "zergeroglu"},
                                     "hardware": {"torque_limit": [80.0, 60.0, 20.0], "encoder_resolution": 1e-6}},
    "osc with (3.27)-(3.28), noise": {"controller": {"kind": "osc", "velocities": "differentiator"},
                                      "uncertainty": {"noise": {"kind": "white", "std": 1e-5}}},
    "osc, noise, hardware": {"controller": {"kind": "osc"}, "uncertainty": {"noise": {"kind": "white", "std": 1e-6}},
                             "hardware": {"torque_limit": [80.0, 60.0, 20.0], "task_sensor_resolution": 1e-6}},
    "jt_pd, noise": {"controller": {"kind": "jt_pd"}, "uncertainty": {"noise": {"kind": "wiener"}}},
}

# Where the closed form's own run moves by more than 1e-9 under a 1-ulp change of q(0), the tolerance of every series
# ("series") or of a metric, with the spread measured (relative to the series' size, or the metric):
# - the saturated torque parts from the closed form's by 7e-8 of its size (1 ulp: 4e-8 to 1.4e-7), s by 1.6e-9;
# - the differentiators' velocity is a difference of samples over one control period, so the roundoff of q is
#   amplified by 1/h: v parts by 3e-10 to 2.1e-9 (1 ulp: 3.5e-10 to 2.2e-9), and the chattering index, a sum of
#   increments of v of 1e-5 N m per step against a v of 10 N m, by 3e-7 (1 ulp: 3e-8);
# - (4.5) on the q differentiator under noise and the hardware effects: max |e^e| (8.6e-5 m) by 1.2e-9 (1 ulp: 1e-9).
LOOSER = {
    "torque limit": {"series": 1e-6},
    "(4.5) with (3.27), noise, hardware": {"max_abs_ee": 1e-8},
    **{case: {"series": 1e-8, "chattering_index": 1e-6} for case in CASES if case.startswith("differentiator")},
}


@functools.cache
def _pair(case: str):
    """(the generic run, the closed form's run) of a case, computed once per process."""
    config = _merge({**SHORT, "robot": {"dynamics": PHYSICAL}}, CASES[case])
    run, cfg = serial_run_from_config(config)
    return simulate_serial(run, cfg.evaluation, cfg.controller.kind), tp.simulate(cfg)


@pytest.mark.parametrize("case", list(CASES))
def test_each_option_on_the_generic_core_is_the_closed_forms_run(case):
    ours, ref = _pair(case)
    tol = LOOSER.get(case, {})
    assert ours.status == ref.status == "ok" and ours.steps == ref.steps
    rec = ours.recording
    for name in ("q", "v", "e", "e_hat", "s", "v_cmd"):
        a, b = getattr(rec, name), getattr(ref, name)
        assert a.shape == b.shape, name
        assert np.abs(a - b).max() <= tol.get("series", 1e-9) * np.abs(b).max(), name
    theirs = ref.metrics()
    assert list(ours.metrics) == list(theirs)
    for name, value in theirs.items():
        assert ours.metrics[name] == pytest.approx(value, rel=tol.get(name, 1e-9), abs=1e-15, nan_ok=True), name


def test_the_options_change_the_run():
    """The oracle above is not vacuous: each option moves the closed form's own torque by far more than its
    tolerance."""
    plain = tp.simulate(_merge({**SHORT, "robot": {"dynamics": PHYSICAL}}, {"controller": BL}))
    for case in ("noise white", "noise wiener", "torque limit", "delay", "encoder and task sensor"):
        _, ref = _pair(case)
        assert np.abs(ref.v - plain.v).max() > 1e-4 * np.abs(plain.v).max(), case


def test_the_paper_differentiator_run_is_the_closed_forms_within_its_own_roundoff_spread():
    """(3.29)-(3.30), 9 s: each generic metric lies within 5 times the change that a 1-ulp change of q_2(0) makes in
    the closed form's own metrics (measured: the generic run's torque norms part by 9.4e-4 and 9.6e-4, the 1-ulp
    run's by 5.4e-4 and 7.0e-4; max |e^a| 6.3e-2 and 2.0e-1)."""
    config = {"controller": PAPER_DIFF, "robot": {"dynamics": PHYSICAL}}
    run, cfg = serial_run_from_config(config)
    ours = simulate_serial(run, cfg.evaluation).metrics
    theirs = tp.simulate(cfg).metrics()
    q0 = [cfg.robot.q0[0], float(np.nextafter(cfg.robot.q0[1], 4.0)), cfg.robot.q0[2]]
    moved = tp.simulate(_merge(config, {"robot": {"q0": q0}})).metrics()
    for name, value in theirs.items():
        assert abs(ours[name] - value) <= 5 * abs(moved[name] - value) + 1e-12 * abs(value), name
    assert abs(moved["torque_norm_l2"] / theirs["torque_norm_l2"] - 1) > 1e-5  # the spread is real


def test_a_5r_arm_runs_the_options_over_its_joints():
    """Noise, the differentiators and every hardware effect on a planar 5R arm: the series follow n, the torque
    limit is one entry per joint and holds, the run tracks the circle."""
    tip = {"length": 0.2, "mass": 0.5, "com": 0.1, "inertia": 0.005}
    links = [{"length": 0.4, "mass": 3.0, "com": 0.2, "inertia": 0.04},
             {"length": 0.36, "mass": 2.5, "com": 0.18, "inertia": 0.027},
             {"length": 0.3, "mass": 1.5, "com": 0.15, "inertia": 0.011}, tip, tip]
    limit = [200.0, 150.0, 60.0, 30.0, 30.0]
    res = tp.simulate({"robot": {"kind": "planar", "links": links}, "controller": PAPER_DIFF,
                       "uncertainty": {"bounds": {}, "noise": {"kind": "white", "std": 1e-6}},
                       "hardware": {"torque_limit": limit, "delay": 1, "encoder_resolution": 1e-6},
                       "simulation": {"t_final": 4.0},
                       "evaluation": {"torque_window": [0.5, 4.0], "error_window": [3.0, 4.0]}})
    assert res.status == "ok"
    assert res.v.shape[1] == res.v_cmd.shape[1] == res.e_hat.shape[1] == 5
    assert np.all(np.abs(res.v) <= np.array(limit))
    assert np.any(np.abs(res.v) == np.array(limit)) and np.any(np.abs(res.v_cmd) > np.array(limit))  # it saturates
    assert np.all(res.v[0] == 0.0)  # the delay: no command is applied before t_1
    assert res.metrics()["max_abs_ee"] < 5e-3
