"""The TSM closed loop on the generic core (sim.serial_loop, control.tsm_serial) against the closed-form 3R loop.

- The paper's arm given by physical parameters, the paper's Section 4 setting, (3.13),(3.23) with exact
  velocities: a whole 9 s run of the generic loop gives the whole-run metrics of ``tsm_pipeline.simulate`` to
  1e-9 relative (measured: 1.7e-13 at most) and its motion to 1e-12 rad.
- Every option of the law (unit vector (3.12), boundary layer (3.23), implicit, objective off (3.25)-(3.26),
  ``norms: true_norms``, the unnormalised N): one control step at random states = ``control.tsm.step``'s to
  1e-12; and the smooth ones (the boundary layer, implicit) on a smooth plant (no Coulomb or Stribeck friction,
  so that the roundoff of the two cores is not decided by a sign(qd) at qd ~ 0, see
  ``test_the_start_amplifies_roundoff``) give the closed loop's motion and torque to 1e-9 over 0.3 s.
- A 5R arm tracks the paper's circle with the same law and bounds, e^a in two components.
"""

from __future__ import annotations

import numpy as np
import pytest

import tsm_pipeline as tp
from tsm_pipeline.config.schemas import RunConfig
from tsm_pipeline.control.tsm import Seen, step
from tsm_pipeline.control.tsm_serial import serial_step as tsm_serial_step
from tsm_pipeline.controllers.tsm import Tsm
from tsm_pipeline.model.chain import planar_chain
from tsm_pipeline.model.kinematics import link_trig
from tsm_pipeline.model.trajectories import desired_motion
from tsm_pipeline.sim.compile import bounds_params, compile_config
from tsm_pipeline.sim.loop import task_error
from tsm_pipeline.sim.serial_loop import control_step_into
from tsm_pipeline.sim.serial_run import serial_run, serial_run_from_config, serial_work, simulate_serial

PHYSICAL = {"kind": "physical", "masses": [3.0, 2.5, 1.5], "com": [0.2, 0.18, 0.15], "inertias": [0.04, 0.027, 0.011]}


def _pair(config):
    run, cfg = serial_run_from_config(config)
    return simulate_serial(run, cfg.evaluation), tp.simulate(cfg)


def test_generic_3r_boundary_layer_run_matches_the_closed_form():
    """(3.13),(3.23), the paper's setting, 9 s: every whole-run metric of the generic loop = the closed form's, 1e-9."""
    ours, ref = _pair({"controller": {"kind": "tsm", "switching": "boundary_layer"}, "robot": {"dynamics": PHYSICAL}})
    assert ours.status == ref.status == "ok" and ours.steps == ref.steps == 900_000
    theirs = ref.metrics()
    assert list(ours.metrics) == list(theirs)
    for name, value in theirs.items():
        assert ours.metrics[name] == pytest.approx(value, rel=1e-9, abs=0.0), name
    # measured: 1.3e-15 rad, though 1 ulp of q(0) moves the motion by 3e-10 rad (test_the_start_amplifies_roundoff)
    np.testing.assert_allclose(ours.recording.q, ref.q, rtol=0, atol=1e-12)


OPTIONS = {
    "unit_vector": {"kind": "tsm"},
    "boundary_layer": {"kind": "tsm", "switching": "boundary_layer"},
    "implicit": {"kind": "tsm", "switching": "implicit"},
    "no_objective": {"kind": "tsm", "objective": False},
    "no_objective_bl": {"kind": "tsm", "objective": False, "switching": "boundary_layer"},
    "true_norms": {"kind": "tsm", "norms": "true_norms"},
    "no_objective_true_norms": {"kind": "tsm", "objective": False, "norms": "true_norms"},
}


@pytest.mark.parametrize("null_space", ["normalized", "unnormalized"])
@pytest.mark.parametrize("option", list(OPTIONS))
def test_every_option_of_the_law_is_the_closed_forms(option, null_space, rng):
    """v, w = d/dt of the integral and s of one control step at 50 random states = control.tsm.step's, to 1e-12."""
    config = {"controller": OPTIONS[option], "robot": {"dynamics": PHYSICAL}, "objective": {"null_space": null_space}}
    run, cfg = serial_run_from_config(config)
    closed = compile_config(cfg)
    m, nt = closed.model, closed.needs.nt
    work = serial_work(run)
    worst = 0.0
    for _ in range(50):
        q, qd = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-2.0, 2.0, 3)
        integral, t = rng.uniform(-1.0, 1.0, 3) * (np.arange(3) < nt), rng.uniform(0.0, 9.0)
        work.q[:], work.qd[:], work.integral[:] = q, qd, integral
        control_step_into(tsm_serial_step, run, work, t)
        qt, qdt = tuple(q), tuple(qd)
        trig, pt = link_trig(qt), desired_motion(m.traj_kind, m.traj_params, t)
        e, ed = task_error(trig, qt, qdt, pt, m)
        seen = Seen(qt, qdt, e[:nt] + (0.0,) * (3 - nt), ed[:nt] + (0.0,) * (3 - nt))
        v, w, _, s_ref = step(trig, seen, pt, tuple(integral), m, closed.bounds, closed.ctl, np.zeros((3, 3, 3)))
        for ours, theirs in ((work.v, v), (work.w[:nt], w[:nt]), (work.s[:nt], s_ref[:nt])):
            worst = max(worst, float(np.abs(ours - np.array(theirs)).max() / np.abs(theirs).max()))
    assert worst < 1e-12


SMOOTH = {"friction": {"d2": 0.0, "d3": 0.0}}


@pytest.mark.parametrize("null_space", ["normalized", "unnormalized"])
@pytest.mark.parametrize("option", ["boundary_layer", "implicit", "no_objective_bl"])
def test_the_smooth_laws_close_the_loop_as_the_closed_form(option, null_space):
    """q, qd, v, e, s and the metrics of a 0.3 s run = the closed loop's, to 1e-9 of their size (smooth plant).

    The unit-vector law (3.12) switches at every step and the true norms make the gain of (3.12) follow dJ/dq:
    their loops amplify the two cores' roundoff to O(1) in the torque within 100 and 10,000 steps, so they are
    checked step by step above.
    """
    T = 0.3
    ours, ref = _pair({"controller": OPTIONS[option], "robot": {"dynamics": PHYSICAL}, "uncertainty": SMOOTH,
                       "objective": {"null_space": null_space}, "simulation": {"t_final": T},
                       "evaluation": {"torque_window": [0.0, T], "error_window": [0.0, T]}})
    rec = ours.recording
    assert ours.status == ref.status == "ok"
    nt = ref.s.shape[1]
    for name, a, b in (("q", rec.q, ref.q), ("qd", rec.qd, ref.qd), ("v", rec.v, ref.v), ("e", rec.e, ref.e),
                       ("s", rec.s[:, :nt], ref.s), ("A", rec.A, ref.A), ("cum", rec.cum, ref.cum)):
        assert np.abs(a - b).max() <= 1e-9 * np.abs(b).max(), name
    theirs = ref.metrics()
    for name, value in theirs.items():
        assert ours.metrics[name] == pytest.approx(value, rel=1e-9, abs=1e-15, nan_ok=True), name


def test_the_start_amplifies_roundoff():
    """Why the option matrix runs on a smooth plant: at q(0) the law's v1 = v2, so qdd_1 = 0 up to roundoff, and
    the sign(qd_1) of (2.3) at the next RK4 stage is the roundoff's sign. A 1-ulp change of q(0) moves the closed
    form's own motion by more than 1e-11 rad in the first step (the paper's windows [1, 9] and [5, 9] forget it)."""
    T = 0.01
    base = {"controller": {"kind": "tsm", "switching": "boundary_layer"}, "simulation": {"t_final": T,
            "record_period": 1e-5}, "evaluation": {"torque_window": [0.0, T], "error_window": [0.0, T]}}
    ref = tp.simulate(base)
    ulp = tp.simulate({**base, "robot": {"q0": [-np.pi / 2, np.nextafter(np.pi / 2, 4.0), 0.0]}})
    assert ref.v[0, 0] == pytest.approx(ref.v[0, 1], rel=1e-15)
    assert np.abs(ulp.q[1] - ref.q[1]).max() > 1e-11


def test_a_5r_arm_tracks_the_circle():
    """The law over n = 5 (r = 3, e^a = Z^T grad A): the paper's gains and bounds track the circle (4.6)."""
    lengths = np.array([0.3, 0.25, 0.2, 0.15, 0.12])
    masses = np.array([2.0, 1.5, 1.2, 0.8, 0.5])
    chain = planar_chain(lengths, masses, lengths / 2, masses * lengths**2 / 12)
    cfg = RunConfig()
    ctl = Tsm(with_objective=True, boundary_layer=True, epsilon=0.1, true_norms=False, implicit=False, hb=0.0,
              c=1.46, c_prime=0.5, lambda0=51.0, lambda1=46.0, alpha1=0.6, alpha2=0.75)
    run = serial_run(chain, lengths * 1.1, ctl, bounds_params(cfg), q0=[-np.pi / 2, np.pi / 2, 0.3, 0.3, 0.3],
                     t_final=6.0)
    res = simulate_serial(run, cfg.evaluation.model_copy(update={"torque_window": (1.0, 6.0),
                                                                  "error_window": (3.0, 6.0)}))
    assert res.status == "ok"
    assert res.recording.e.shape[1] == 5 and res.recording.s.shape[1] == 5
    assert res.metrics["max_abs_ee"] < 1e-3
    assert res.metrics["max_abs_ea"] < 1e-3


def test_what_the_generic_loop_does_not_cover_is_named():
    with pytest.raises(ValueError, match="uncertainty.Y_hat: the baselines on the generic core take their model"):
        serial_run_from_config({"controller": {"kind": "zergeroglu"}, "robot": {"dynamics": PHYSICAL},
                                "uncertainty": {"Y_hat": [7.7, 2.4, 0.4, 2.6, 1.3, 1.2, 128.0, 64.0, 16.0, 2.0, 2.0]}})
    with pytest.raises(ValueError, match=r"robot.dynamics: the generic core needs the physical link parameters"):
        serial_run_from_config({})
