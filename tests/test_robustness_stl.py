"""rho_track against an independent STL monitor (rtamt): the robustness of

    always[a, b] (tolerance - |e^e_1| >= 0 and tolerance - |e^e_2| >= 0)

at t = 0 over a discrete-time trace is min over the window of the margins, which is what ``pipeline.robustness``
computes as tolerance - metrics.max_abs_ee. Skipped without rtamt (it is in the test extra)."""

import numpy as np
import pytest

from tsm_pipeline import simulate
from tsm_pipeline.pipeline.robustness import rho
from tsm_pipeline.sim.metrics import run_metrics

rtamt = pytest.importorskip("rtamt")
TOL = 1e-3


def stl_rho_track(t: np.ndarray, e: np.ndarray, window: tuple[float, float], tol: float = TOL) -> float:
    """rtamt's robustness of always[a, b] (tol - |e_1| >= 0 and tol - |e_2| >= 0) at the first sample; the window
    in samples of the uniform grid t."""
    h = float(t[1] - t[0])
    a, b = (round((w - t[0]) / h) for w in window)
    spec = rtamt.StlDiscreteTimeSpecification()
    for name in ("e1", "e2"):
        spec.declare_var(name, "float")
    spec.spec = f"always[{a}:{b}] (({tol!r} - abs(e1) >= 0) and ({tol!r} - abs(e2) >= 0))"
    spec.parse()
    out = spec.evaluate({"time": [float(k) for k in range(t.size)], "e1": e[:, 0].tolist(), "e2": e[:, 1].tolist()})
    return float(out[0][1])


def test_on_a_synthetic_trace_rtamt_and_rho_track_agree_and_so_does_the_hand_computed_value():
    t = np.arange(0.0, 9.01, 0.5)
    e = np.zeros((t.size, 3))
    e[:, :2] = 1e-4
    e[t == 2.0, 0] = 0.5  # outside the window [5, 9]
    e[t == 6.0, 1] = -4e-4
    m = run_metrics(t, e, np.zeros(t.size), np.ones(t.size), np.zeros((t.size, 3)), error_window=(5.0, 9.0))
    assert rho("rho_track", m) == pytest.approx(6e-4, abs=1e-15)
    assert stl_rho_track(t, e, (5.0, 9.0)) == pytest.approx(rho("rho_track", m), abs=1e-15)
    assert stl_rho_track(t, e, (0.0, 9.0)) == pytest.approx(TOL - 0.5, abs=1e-15)  # the spike falsifies it


@pytest.mark.parametrize("controller", [{"kind": "tsm", "switching": "boundary_layer"}, {"kind": "zergeroglu"}])
def test_on_a_simulated_run_rtamt_and_rho_track_agree(controller):
    r = simulate({"controller": controller, "simulation": {"t_final": 1.0},
                  "evaluation": {"torque_window": [0.0, 1.0], "error_window": [0.5, 1.0]}})
    m = r.metrics()
    ours = rho("rho_track", m)
    assert np.isfinite(ours)
    assert stl_rho_track(r.t, r.e, (0.5, 1.0)) == pytest.approx(ours, rel=1e-12, abs=1e-15)
