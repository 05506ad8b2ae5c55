"""The fixed-step simulator (ZOH control, RK4 plant) converges to the continuous-time closed loop.

Oracle: ``reference_ivp.solve_reference`` integrates the same closed loop as one ODE with the
controller evaluated continuously, by scipy's adaptive RK45 at rtol = 1e-10 (cross-checked against
DOP853 at rtol = 1e-12). The simulator differs from it only by its time discretisation:

- the zero-order hold delays the control by h/2 on average, an O(h) global error;
- forward Euler on the integral term of s (3.10) is also O(h);
- RK4 on the plant under a held torque is O(h^4), negligible at h = 1e-5 s.

So err(h) = kappa h + O(h^2). Over the first 0.05 s of the paper's scenario kappa is measured at
2.4 rad/s (boundary-layer TSM) and 3.5 rad/s (baseline) in q, giving 2.4e-5 and 3.5e-5 rad at
h = 1e-5 s. The test bounds kappa by 5 rad/s, checks that the observed order over
h = 2e-5, 1e-5, 5e-6 s is 1, and that Richardson extrapolation 2 q(h) - q(2h) removes the O(h) term
(a modelling mismatch between the two would survive both). Only smooth switching is used: the
unit-vector law and the differentiators put the continuous loop on a sliding mode, where an adaptive
explicit integrator crawls (see benchmarks/bench_sim.py). The horizon ends before joint 3's first
velocity reversal (t = 0.0558 s for the boundary-layer TSM), where the Coulomb/Stribeck sign(qd) of
(2.3) makes the joint stick: a sliding mode of the plant, with the same effect on the reference.
"""

from __future__ import annotations

import numpy as np
import pytest

from tsm_pipeline import paper, simulate
from tsm_pipeline.sim.reference import solve_reference

HORIZON = 0.05  # s
STEPS = (2e-5, 1e-5, 5e-6)  # s, control period = integration step
KAPPA_MAX = 5.0  # rad/s, bound on err_q(h) / h
CONTROLLERS = {c.case: c.config for c in (paper.C323, paper.C45)}


def _fixed_step_q(controller: dict, h: float) -> np.ndarray:
    sim = {"t_final": HORIZON, "dt": h, "control_period": h, "record_period": HORIZON / 10}
    window = [0, HORIZON]  # the metrics' windows must lie inside the run
    result = simulate({"controller": controller, "simulation": sim,
                       "evaluation": {"torque_window": window, "error_window": window}})
    assert result.status == "ok"
    assert result.t[-1] == pytest.approx(HORIZON, abs=1e-12)
    return result.q[-1]


@pytest.fixture(scope="module", params=list(CONTROLLERS))
def runs(request):
    controller = CONTROLLERS[request.param]
    ref = solve_reference({"controller": controller}, t_final=HORIZON, t_eval=[HORIZON], rtol=1e-10, atol=1e-12)
    assert ref.success, ref.message
    q_fixed = {h: _fixed_step_q(controller, h) for h in STEPS}
    return controller, ref.q[-1], q_fixed


def test_reference_is_converged(runs):
    """The oracle's own error is far below the O(h) difference under test."""
    controller, q_ref, _ = runs
    tighter = solve_reference({"controller": controller}, t_final=HORIZON, t_eval=[HORIZON], method="DOP853",
                              rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(q_ref, tighter.q[-1], rtol=0, atol=1e-9)


def test_fixed_step_matches_continuous_loop_to_zoh_order(runs):
    """|q_sim(T) - q_ref(T)| <= kappa h at the default step h = 1e-5 s."""
    _, q_ref, q_fixed = runs
    h = 1e-5
    err = np.abs(q_fixed[h] - q_ref).max()
    assert err <= KAPPA_MAX * h, f"err = {err:.3e} rad"


def test_difference_vanishes_at_first_order(runs):
    """Halving h halves the difference (observed order 1), so it is discretisation, not model mismatch."""
    _, q_ref, q_fixed = runs
    err = [np.abs(q_fixed[h] - q_ref).max() for h in STEPS]
    orders = np.log2(np.array(err[:-1]) / np.array(err[1:]))
    assert np.all((orders > 0.8) & (orders < 1.2)), f"errors {err}, observed orders {orders}"


def test_richardson_extrapolation_removes_the_zoh_term(runs):
    """2 q(h) - q(2h) cancels the O(h) term: at h = 5e-6 s it is >= 10x closer to the reference."""
    _, q_ref, q_fixed = runs
    h = STEPS[-1]
    plain = np.abs(q_fixed[h] - q_ref).max()
    extrapolated = np.abs(2.0 * q_fixed[h] - q_fixed[STEPS[-2]] - q_ref).max()  # STEPS[-2] = 2 h
    assert extrapolated < 0.1 * plain, f"plain {plain:.3e}, extrapolated {extrapolated:.3e}"
