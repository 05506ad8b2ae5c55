"""A planar arm of any n runs through ``simulate`` on the generic core (issue 21 items 2 and 6).

- n = 3 with the paper arm's links and the same ``uncertainty`` block is the paper's arm with ``dynamics:
  {kind: physical}`` of those parameters: the two cores (generic, closed form) give the same run to 1e-9.
- Friction per joint: a link's own friction equal to ``uncertainty.friction`` is the same run; another one is
  not. The result's series follow n; what the generic loop does not cover yet is refused, naming the field
  (the options of the closed loop: tests/test_serial_loop_options.py).
"""

from __future__ import annotations

import numpy as np
import pytest

import tsm_pipeline as tp
from tsm_pipeline.config.series import SERIES

LINKS = [{"length": 0.4, "mass": 3.0, "com": 0.2, "inertia": 0.04},
         {"length": 0.36, "mass": 2.5, "com": 0.18, "inertia": 0.027},
         {"length": 0.3, "mass": 1.5, "com": 0.15, "inertia": 0.011}]
PHYSICAL = {"kind": "physical", "masses": [3.0, 2.5, 1.5], "com": [0.2, 0.18, 0.15], "inertias": [0.04, 0.027, 0.011]}
PAPER_UNCERTAINTY = {"X_hat": [0.5, 0.28, 0.35], "X_lower": [0.3, 0.25, 0.25], "X_upper": [0.55, 0.45, 0.4],
                     "bounds": {}}
SHORT = {"simulation": {"t_final": 2.0}, "evaluation": {"torque_window": [0.5, 2.0], "error_window": [1.5, 2.0]},
         "controller": {"kind": "tsm", "switching": "boundary_layer"}}


def planar(links=LINKS, **more) -> dict:
    """A planar arm's run with the paper's printed bounds (its default, computed, makes the explicit switching's
    gain some 1e3 times larger: it diverges at dt = 1e-5, docs/interpretation.md)."""
    unc = {"bounds": {}, **more.pop("uncertainty", {})}
    return {**SHORT, "robot": {"kind": "planar", "links": links}, "uncertainty": unc, **more}


def test_the_planar_3r_is_the_paper_arm_given_by_its_physical_parameters():
    ours = tp.simulate(planar(uncertainty=PAPER_UNCERTAINTY))
    ref = tp.simulate({**SHORT, "robot": {"dynamics": PHYSICAL}})
    assert ours.status == ref.status == "ok" and ours.steps == ref.steps == 200_000
    theirs = ref.metrics()
    for name, value in ours.metrics().items():  # 1e-8: the two cores' roundoff parts at the start's friction stick
        assert value == pytest.approx(theirs[name], rel=1e-8, abs=0.0, nan_ok=True), name  # test_serial_loop.py
    # the motion: a single torque sample at the start's stick differs (by 5e-3 of 28 N m), the motion by < 1e-7
    np.testing.assert_allclose(ours.q, ref.q, rtol=0, atol=1e-7)
    np.testing.assert_allclose(ours.e, ref.e, rtol=0, atol=1e-7)


def test_friction_per_joint_is_the_links_own_or_the_uncertainty_blocks():
    same = [{**link, "friction": {"d0": 2.0, "d1": 2.0, "d2": 5.0, "d3": 2.0, "d4": 0.2}} for link in LINKS]
    base = tp.simulate(planar())
    assert np.array_equal(tp.simulate(planar(same)).q, base.q)
    stiffer = [LINKS[0], {**LINKS[1], "friction": {"d2": 10.0}}, LINKS[2]]
    assert not np.allclose(tp.simulate(planar(stiffer)).q, base.q, rtol=0, atol=1e-9)


def test_a_5r_arms_result_follows_n_and_tracks_the_circle():
    tip = {"length": 0.2, "mass": 0.5, "com": 0.1, "inertia": 0.005}
    four = {"simulation": {"t_final": 4.0}, "evaluation": {"torque_window": [0.5, 4.0], "error_window": [3.0, 4.0]}}
    res = tp.simulate(planar(LINKS + [tip, tip], **four))  # from e^e(0) = (0.51, -0.8) m
    assert res.status == "ok"
    n, k = 5, len(res.t)
    assert res.q.shape == res.v.shape == res.e.shape == res.s.shape == res.v_cmd.shape == (k, n)
    assert [c for c in res.to_frame().columns if c.startswith("q") and not c.startswith("qd")] == \
        ["q1", "q2", "q3", "q4", "q5"]
    assert set(res.series) == {s.name for s in SERIES}
    assert np.allclose(res.q[0], (-np.pi / 2, np.pi / 2, 0.0, 0.0, 0.0))
    metrics = res.metrics()
    assert metrics["max_abs_ee"] < 5e-3 and metrics["max_abs_ea"] < 1e-3  # ||e^a||, 3 components, over [3, 4] s


def test_what_the_generic_loop_does_not_cover_yet_is_refused_naming_the_field():
    """A baseline's inertial estimate is the paper arm's regressor Y_hat; a planar arm's schema refuses it."""
    with pytest.raises(ValueError, match=r"uncertainty.Y_hat is the paper arm's estimate"):
        tp.simulate(planar(controller={"kind": "osc"}, uncertainty={"Y_hat": [1.0] * 11}))
