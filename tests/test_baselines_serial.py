"""The baselines on the generic core (control.osc.serial_law, control.jt_pd.serial_law, control.zergeroglu.serial_law)
against their closed forms.

- One control step at 50 random states = ``control.osc.step`` / ``control.jt_pd.step`` / ``control.zergeroglu.step``
  of the closed form, to 1e-12, for every option (null space at the acceleration or the torque level; exact or
  damped pseudo-inverse; (4.5) with the true or the estimated kinematics, its smooth or implicit v_R, its signs as
  printed), on the paper's arm given by physical parameters (its Y_hat null: the true model, as on the generic core).
- A closed loop of each on a smooth plant, 0.3 s: the motion and torque of the closed form's loop, to 1e-9.
- On a planar 5R arm both track the paper's circle (a run through ``simulate``).
"""

from __future__ import annotations

import numpy as np
import pytest

import tsm_pipeline as tp
from tsm_pipeline.control import jt_pd as jt_pd_closed
from tsm_pipeline.control import osc as osc_closed
from tsm_pipeline.control import zergeroglu as zerg_closed
from tsm_pipeline.control.tsm import Seen
from tsm_pipeline.model.kinematics import link_trig
from tsm_pipeline.model.trajectories import desired_motion
from tsm_pipeline.sim.compile import compile_config
from tsm_pipeline.sim.loop import task_error
from tsm_pipeline.sim.serial_loop import control_step_into
from tsm_pipeline.sim.serial_run import serial_run_from_config, serial_work

PHYSICAL = {"kind": "physical", "masses": [3.0, 2.5, 1.5], "com": [0.2, 0.18, 0.15], "inertias": [0.04, 0.027, 0.011]}
CASES = {
    "osc": (osc_closed.serial_step, osc_closed.step, {"kind": "osc"}),
    "osc_torque_null": (osc_closed.serial_step, osc_closed.step, {"kind": "osc", "null_space": "torque"}),
    "osc_damped": (osc_closed.serial_step, osc_closed.step, {"kind": "osc", "pseudo_inverse": "damped", "mu": 0.05}),
    "jt_pd": (jt_pd_closed.serial_step, jt_pd_closed.step, {"kind": "jt_pd"}),
    "jt_pd_damped": (jt_pd_closed.serial_step, jt_pd_closed.step,
                     {"kind": "jt_pd", "pseudo_inverse": "damped", "mu": 0.05}),
    "zergeroglu": (zerg_closed.serial_step, zerg_closed.step, {"kind": "zergeroglu"}),
    "zergeroglu_estimated_implicit": (zerg_closed.serial_step, zerg_closed.step,
                                      {"kind": "zergeroglu", "kinematics": "estimated", "robust_term": "implicit"}),
    "zergeroglu_as_printed": (zerg_closed.serial_step, zerg_closed.step,
                              {"kind": "zergeroglu", "r_sign": "as_printed", "null_space_sign": "as_printed"}),
}


@pytest.mark.parametrize("case", list(CASES))
def test_one_step_of_each_baseline_is_the_closed_forms(case, rng):
    ours_step, closed_step, controller = CASES[case]
    run, cfg = serial_run_from_config({"controller": controller, "robot": {"dynamics": PHYSICAL}})
    closed = compile_config(cfg)
    m = closed.model
    work = serial_work(run)
    worst = 0.0
    for _ in range(50):
        q, qd, t = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-2.0, 2.0, 3), rng.uniform(0.0, 9.0)
        work.q[:], work.qd[:] = q, qd
        control_step_into(ours_step, run, work, t)
        qt, qdt = tuple(q), tuple(qd)
        trig, pt = link_trig(qt), desired_motion(m.traj_kind, m.traj_params, t)
        e, ed = task_error(trig, qt, qdt, pt, m)
        seen = Seen(qt, qdt, (e[0], e[1], 0.0), (ed[0], ed[1], 0.0))
        v, _, e_ref, s_ref = closed_step(trig, seen, pt, (0.0, 0.0, 0.0), m, closed.bounds, closed.ctl,
                                         np.zeros((3, 3, 3)))
        worst = max(worst, float(np.abs(work.v - np.array(v)).max() / np.abs(v).max()))
        ns = closed.needs.ns  # the e^e-dot it used; the r of (4.5)
        np.testing.assert_allclose(work.s[:ns], s_ref[:ns], rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(work.e[:2], e_ref[:2], rtol=1e-12, atol=1e-14)  # the e^e it used or computed
    assert worst < 1e-12


@pytest.mark.parametrize("controller", [{"kind": "osc"}, {"kind": "jt_pd"}])
def test_each_baselines_loop_on_the_generic_core_is_the_closed_loop(controller):
    """A 0.3 s run on a smooth plant (no Coulomb or Stribeck friction): q, v, e and the metrics to 1e-9."""
    T = 0.3
    config = {"controller": controller, "robot": {"dynamics": PHYSICAL},
              "uncertainty": {"friction": {"d2": 0.0, "d3": 0.0}}, "simulation": {"t_final": T},
              "evaluation": {"torque_window": [0.0, T], "error_window": [0.0, T]}}
    from tsm_pipeline.sim.serial_run import simulate_serial

    run, cfg = serial_run_from_config(config)
    ours, ref = simulate_serial(run, cfg.evaluation, cfg.controller.kind), tp.simulate(cfg)
    assert ours.status == ref.status == "ok"
    rec = ours.recording
    for name, a, b in (("q", rec.q, ref.q), ("v", rec.v, ref.v), ("e", rec.e[:, :2], ref.e[:, :2]),
                       ("s", rec.s, ref.s), ("cum", rec.cum, ref.cum)):
        assert np.abs(a - b).max() <= 1e-9 * np.abs(b).max(), name


@pytest.mark.parametrize("controller", [{"kind": "osc"}, {"kind": "jt_pd"}])
def test_both_baselines_track_the_circle_on_a_planar_5r_arm(controller):
    tip = {"length": 0.2, "mass": 0.5, "com": 0.1, "inertia": 0.005}
    links = [{"length": 0.4, "mass": 3.0, "com": 0.2, "inertia": 0.04},
             {"length": 0.36, "mass": 2.5, "com": 0.18, "inertia": 0.027},
             {"length": 0.3, "mass": 1.5, "com": 0.15, "inertia": 0.011}, tip, tip]
    res = tp.simulate({"robot": {"kind": "planar", "links": links}, "controller": controller,
                       "simulation": {"t_final": 3.0}, "evaluation": {"torque_window": [1.0, 3.0],
                                                                     "error_window": [2.0, 3.0]}})
    assert res.status == "ok" and res.q.shape[1] == 5 and res.s.shape[1] == res.e_hat.shape[1] == 2
    assert res.metrics()["max_abs_ee"] < 5e-3  # from 0.95 m off at t = 0; the friction is not compensated
