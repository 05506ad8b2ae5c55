"""Theorem 1's bounds computed for an arm (sim.bounds_estimate) bound what a real run meets, and the audit
(the diagnostics) holds for any n: the generic one is the closed form's at n = 3."""

from __future__ import annotations

import numpy as np
import pytest

from tsm_pipeline import simulate
from tsm_pipeline.config.identity import run_id
from tsm_pipeline.config.schemas import ComputedBounds, ModelBounds, RunConfig
from tsm_pipeline.model import serial as se
from tsm_pipeline.model.chain import chain_data, planar_chain
from tsm_pipeline.pipeline.runner import execute_run
from tsm_pipeline.sim.bounds_estimate import coriolis_gain, estimate_bounds, upper_line
from tsm_pipeline.sim.compile import computed_bounds
from tsm_pipeline.sim.contract import BOUNDS_METRICS, DIAGNOSTICS
from tsm_pipeline.sim.diagnostics import assumption_diagnostics

# experiments/planar_arms.yaml: the closed-form 3R with physical parameters, and its 5R
PHYSICAL = {"kind": "physical", "masses": [3.0, 2.7, 2.25], "com": [0.2, 0.18, 0.15],
            "inertias": [0.04, 0.02916, 0.016875]}
BOX = {"X_hat": [0.5, 0.28, 0.35], "X_lower": [0.28, 0.252, 0.21], "X_upper": [0.56, 0.504, 0.42]}
LINKS3 = [{"length": x, "mass": m, "com": c, "inertia": i} for x, m, c, i in
          zip([0.4, 0.36, 0.3], PHYSICAL["masses"], PHYSICAL["com"], PHYSICAL["inertias"], strict=True)]
LINKS5 = [{"length": 0.3, "mass": 2.25, "com": 0.15, "inertia": 0.016875},
          {"length": 0.25, "mass": 1.875, "com": 0.125, "inertia": 0.0097656},
          {"length": 0.2, "mass": 1.5, "com": 0.1, "inertia": 0.005},
          {"length": 0.16, "mass": 1.2, "com": 0.08, "inertia": 0.00256},
          {"length": 0.15, "mass": 1.125, "com": 0.075, "inertia": 0.0021094}]
T = 4.0  # the transient from q(0) and most of a turn of the circle
SHORT = {"simulation": {"t_final": T}, "evaluation": {"torque_window": [1.0, T], "error_window": [2.0, T]}}


def computed(cfg: RunConfig) -> RunConfig:
    return cfg.model_copy(update={"uncertainty": cfg.uncertainty.model_copy(update={"bounds": ComputedBounds()})})


def along_run(cfg: RunConfig):
    """The run's audit, its motion, and the bounds computed for the same arm, trajectory and horizon."""
    result = simulate(cfg)
    assert result.status == "ok"
    return result, result.diagnostics(), computed_bounds(computed(cfg))


def assert_bounds_hold(result, diag, est, chain):
    """Every computed upper bound is above what the run meets, a below it: (2.13), (2.15), (3.3), (2.4)."""
    assert est.a <= diag["lambda_min"].min()
    assert est.Lambda_max >= diag["norm_Minv"].max()
    r = np.linalg.norm(result.q - np.asarray(result.config.robot.q_init), axis=1)
    assert np.all(est.c3 + est.c4 * r >= diag["norm_J"])
    assert np.all(est.c5 + est.c6 * r >= diag["norm_dJ"])
    data, zero = chain_data(chain), np.zeros(chain.n)
    G, Cqd = [], []
    for q, qd in zip(result.q[::20], result.qd[::20], strict=True):
        q, qd = np.ascontiguousarray(q), np.ascontiguousarray(qd)
        se.rnea_into(chain, data, q, zero, zero, 1.0)
        G.append(np.linalg.norm(data.tau))
        se.rnea_into(chain, data, q, qd, zero, 0.0)
        Cqd.append(np.linalg.norm(data.tau) / max(qd @ qd, 1e-300))
    assert est.c2 >= max(G)
    assert est.c1 >= max(Cqd)
    nqd = np.linalg.norm(result.qd, axis=1)
    alpha0 = (est.d0_upper * r + est.d1_upper * nqd + est.d2_upper + est.d3_upper * np.exp(-est.d4_lower * nqd**2))
    assert np.all(alpha0 >= diag["norm_D"] - 1e-12)  # (2.2): ||D|| <= alpha_0


def test_computed_bounds_hold_along_a_run_of_the_paper_arm():
    """The closed-form 3R with the study's physical parameters, run with the paper's printed bounds (its motion does
    not depend on the bounds' region): every estimate bounds the audit's along-run extremes; the printed a,
    Lambda_max, c3, c5 are violated by the same run (Section 4 calls them rough)."""
    cfg = RunConfig.model_validate({"robot": {"X": [0.4, 0.36, 0.3], "dynamics": PHYSICAL}, "uncertainty": BOX,
                                    **SHORT})
    result, diag, est = along_run(cfg)
    chain = planar_chain([0.4, 0.36, 0.3], PHYSICAL["masses"], PHYSICAL["com"], PHYSICAL["inertias"])
    assert_bounds_hold(result, diag, est, chain)
    printed = ModelBounds()
    assert diag["norm_Minv"].max() > printed.Lambda_max and diag["norm_J"].max() > printed.c3
    assert diag["lambda_min"].min() < printed.a and diag["norm_dJ"].max() > printed.c5
    # not vacuous: within a factor of 2 of what the run meets (the region is the run's, plus 0.2 rad); a holds for
    # every X_hat of the box (2.6), the run has one: a at that X_hat alone is within 2 too
    assert est.Lambda_max < 2 * diag["norm_Minv"].max()
    assert est.c3 < 2 * diag["norm_J"].max() and est.c5 < 2 * diag["norm_dJ"].max()
    q0 = np.array(cfg.robot.q0)
    at_X_hat = estimate_bounds(chain, X_hat=BOX["X_hat"], X_lower=BOX["X_hat"], X_upper=BOX["X_hat"], q0=q0, q_rest=q0,
                               cK=0.05, normalized=True, trajectory=(0, np.array([0.4, 0.4, 0.15, 1, 0.0])), t_final=T)
    assert est.a <= at_X_hat.a <= diag["lambda_min"].min() < 2 * at_X_hat.a


def test_computed_bounds_hold_along_a_run_of_a_5r_arm():
    """The planar_arms study's 5R (r = 3) under its printed bounds: the same checks on the generic core."""
    cfg = RunConfig.model_validate({"robot": {"kind": "planar", "links": LINKS5},
                                    "uncertainty": {"X_hat": [0.375, 0.19445, 0.23334, 0.2, 0.11667], "bounds": {}},
                                    **SHORT})
    result, diag, est = along_run(cfg)
    from tsm_pipeline.sim.arm_chain import true_chain

    assert_bounds_hold(result, diag, est, true_chain(cfg)[0])


def test_the_coriolis_gain_bounds_c_qd_over_unit_velocities_and_is_tight_to_sqrt_n():
    """max_{||u|| = 1} ||C(q, u) u|| <= coriolis_gain <= sqrt(n) max_{||u|| = 1} ||C(q, u) u|| (sampled u)."""
    rng = np.random.default_rng(3)
    for n in (3, 5):
        chain = planar_chain(rng.uniform(0.1, 0.4, n), rng.uniform(0.5, 3, n), rng.uniform(0.05, 0.1, n),
                             rng.uniform(0.001, 0.02, n))
        data = chain_data(chain)
        q = rng.uniform(-2, 2, n)
        gain = coriolis_gain(chain, data, q)
        u = rng.normal(size=(4000, n))
        u /= np.linalg.norm(u, axis=1)[:, None]
        sampled = max(np.linalg.norm(se.coriolis_times_qd(chain, q, ui)) for ui in u)
        assert sampled <= gain * (1 + 1e-12)
        assert gain <= np.sqrt(n) * sampled


def test_the_envelope_line_lies_above_every_sample_and_touches_one():
    rng = np.random.default_rng(0)
    r = rng.uniform(0, 2, 200)
    y = 1.0 + 0.3 * r + rng.uniform(0, 0.2, 200)
    c, s = upper_line(r, y)
    assert s == pytest.approx(0.3, abs=0.05)
    assert np.all(c + s * r >= y) and np.min(c + s * r - y) == 0.0
    assert upper_line(r, 5.0 - r)[1] == 0.0  # a falling cloud: a flat line at its max
    assert upper_line(r, 5.0 - r)[0] == pytest.approx((5.0 - r).max())


def test_the_estimate_is_seeded_and_its_safety_factor_scales_it():
    chain = planar_chain([0.4, 0.36, 0.3], PHYSICAL["masses"], PHYSICAL["com"], PHYSICAL["inertias"])
    q0 = np.array([-np.pi / 2, np.pi / 2, 0.0])
    kw = dict(**BOX, q0=q0, q_rest=q0, cK=0.05, normalized=True, trajectory=(0, np.array([0.4, 0.4, 0.15, 1, 0.0])),
              t_final=T)
    one, again = estimate_bounds(chain, **kw, safety=1.0), estimate_bounds(chain, **kw, safety=1.0)
    assert one == again
    assert estimate_bounds(chain, **kw, safety=1.0, seed=1) != one
    safe = estimate_bounds(chain, **kw, safety=1.5)
    assert safe.Lambda_max == pytest.approx(1.5 * one.Lambda_max) and safe.a == pytest.approx(one.a / 1.5)
    # the region of margin 0 (the reference postures) lies inside every other
    ref = estimate_bounds(chain, **kw, safety=1.0, margin=0.0)
    assert ref.Lambda_max <= one.Lambda_max and ref.c2 <= one.c2 and ref.a >= one.a


def test_bounds_are_computed_when_asked_for_and_the_printed_ones_stay_every_arms_default():
    planar = RunConfig.model_validate({"robot": {"kind": "planar", "links": LINKS3}})
    assert planar.uncertainty.bounds == ModelBounds()  # not computed by default: docs/interpretation.md, item 15
    asked = RunConfig.model_validate({"robot": {"kind": "planar", "links": LINKS3},
                                      "uncertainty": {"bounds": "computed"}})
    assert isinstance(asked.uncertainty.bounds, ComputedBounds)
    assert RunConfig().uncertainty.bounds == ModelBounds()
    assert run_id({}) == "686b71bd63e5ae94"
    short = RunConfig.model_validate({"robot": {"X": [0.4, 0.36, 0.3], "dynamics": PHYSICAL},
                                      "uncertainty": {"bounds": "computed"}})
    assert short.uncertainty.bounds == ComputedBounds()
    assert run_id(short) != run_id(short.model_copy(update={"uncertainty": short.uncertainty.model_copy(
        update={"bounds": ComputedBounds(margin=0.3)})}))
    # a planar arm given its bounds as values is the run it was before bounds could be computed
    assert isinstance(RunConfig.model_validate({"robot": {"kind": "planar", "links": LINKS3},
                                                "uncertainty": {"bounds": {}}}).uncertainty.bounds, ModelBounds)


@pytest.mark.parametrize("bad, says", [
    ({"uncertainty": {"bounds": "computed"}}, "robot.dynamics as {kind: physical"),
    ({"uncertainty": {"bounds": "estimated"}}, "write 'computed'"),
    ({"robot": {"kind": "planar", "links": LINKS3}, "uncertainty": {"bounds": {"kind": "computed", "safety": 0.5}}},
     "safety"),
])
def test_a_bad_bounds_section_names_the_fix(bad, says):
    with pytest.raises(ValueError, match="uncertainty.bounds") as info:
        RunConfig.model_validate(bad)
    assert says in str(info.value)


def test_the_generic_audit_is_the_closed_form_one_at_n_3():
    """Theorem 1's diagnostics on the generic core = the closed form's (1e-12) on the same motion, with and without
    the objective (then J is j)."""
    rng = np.random.default_rng(1)
    q = np.array([-1.2, 1.9, 0.2]) + rng.uniform(-0.3, 0.3, (200, 3))
    qd = rng.normal(size=(200, 3))
    t = np.arange(200) * 1e-3
    for objective in (True, False):
        ctl = {"controller": {"kind": "tsm", "objective": objective}}
        paper = assumption_diagnostics(RunConfig.model_validate(
            {"robot": {"X": [0.4, 0.36, 0.3], "dynamics": PHYSICAL}, "uncertainty": BOX, **ctl}), t, q, qd)
        generic = assumption_diagnostics(RunConfig.model_validate(
            {"robot": {"kind": "planar", "links": LINKS3}, "uncertainty": {**BOX, "bounds": {}}, **ctl}), t, q, qd)
        assert list(generic) == [d.name for d in DIAGNOSTICS]
        for name in paper:
            np.testing.assert_allclose(generic[name], paper[name], rtol=1e-11, atol=1e-12, err_msg=name)


def test_a_planar_run_stores_its_audit_and_its_computed_bounds():
    cfg = RunConfig.model_validate({"robot": {"kind": "planar", "links": LINKS5},
                                    "uncertainty": {"bounds": "computed"},
                                    "controller": {"kind": "tsm", "switching": "implicit"},
                                    "simulation": {"t_final": 0.05},
                                    "evaluation": {"torque_window": [0, 0.05], "error_window": [0, 0.05]}})
    rec = execute_run(run_id(cfg), cfg.model_dump(mode="json"))
    assert rec["status"] == "ok", rec.get("error")
    assert sorted(rec["diagnostics"]) == sorted(d.name for d in DIAGNOSTICS)
    assert rec["diagnostics"]["norm_J"].shape == rec["arrays"]["t"].shape
    est = computed_bounds(cfg)
    assert {q.name: rec["metrics"][q.name] for q in BOUNDS_METRICS} == {
        f"bounds_{k}": v for k, v in est.values().items()}
    assert np.all(rec["diagnostics"]["a"] == est.a)  # the audit reads the bounds the law was given


def test_what_reads_the_bounds_as_values_reads_the_computed_ones():
    """b_nominal: a of the implicit switching (planar arm) and Zergeroglu's h Lambda_max (paper arm) take the
    computed a and Lambda_max."""
    from tsm_pipeline.sim.compile import compile_config
    from tsm_pipeline.sim.serial_run import serial_run_from_config

    planar = RunConfig.model_validate({"robot": {"kind": "planar", "links": LINKS5},
                                       "uncertainty": {"bounds": "computed"},
                                       "controller": {"kind": "tsm", "switching": "implicit", "b_nominal": "a"}})
    run, _ = serial_run_from_config(planar)
    assert run.ctl.hb == pytest.approx(planar.simulation.control_period * computed_bounds(planar).a, rel=1e-12)
    assert run.bounds == computed_bounds(planar).record()
    paper = RunConfig.model_validate({"robot": {"X": [0.4, 0.36, 0.3], "dynamics": PHYSICAL},
                                      "uncertainty": {**BOX, "bounds": "computed"},
                                      "controller": {"kind": "zergeroglu"}})
    compiled = compile_config(paper)
    assert compiled.ctl.hb == pytest.approx(paper.simulation.control_period * computed_bounds(paper).Lambda_max)
    assert compiled.bounds.Lambda_max == computed_bounds(paper).Lambda_max
