"""Which solver for the least-torque tracker: our feasible Newton SQP against scipy's trust-constr (issue 20).

    .venv/bin/python benchmarks/bench_least_torque_solvers.py

The same collocated problem (the paper's arm on [1, 2.5] s, q(0)'s elbow branch, the L2 reading, 12 quintic
intervals, friction smoothed with delta = 0.0625 rad/s, from the A-optimal tracker): the least torque each
finds, its largest task residual at the collocation points, and its CPU time. trust-constr gets the same exact
derivatives (gradient, the finite-difference Hessian of the objective, the task's Jacobian and curvature).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import scipy.optimize as so

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tsm_pipeline.sim import least_torque as lt  # noqa: E402
from tsm_pipeline.sim import torque_floors as tf  # noqa: E402
from tsm_pipeline.sim.arm import PaperArm  # noqa: E402

WINDOW, N, DELTA = (1.0, 2.5), 12, 0.0625


def main() -> None:
    cfg = {"evaluation": {"torque_window": list(WINDOW)}}
    arm, target, cons = PaperArm.from_config(cfg), tf.paper_target(cfg), tf.constraints(cfg, "elbow")
    q = tf.starts(cfg, WINDOW)["A-optimal"]
    start = lt.fit_motion(np.linspace(*WINDOW, q.shape[0]), q, WINDOW, N, 5)

    t0 = time.process_time()
    ours = lt.least_torque(arm, target, start, cons, "l2", smoothing=(DELTA,))
    cpu_ours = time.process_time() - t0
    print(f"feasible Newton SQP : L2 {ours.smoothed:.6f}  {ours.iterations:4d} steps  {cpu_ours:6.2f} s of CPU")

    prob = lt._Problem(arm, start.knots, start.degree, target, 4)
    G, g = prob.inequalities(cons)
    x0 = lt._project(prob, lt._strictly_inside(start, cons).coefficients.ravel(), G, g)
    evals = {"n": 0}

    def fun(x):
        evals["n"] += 1
        return prob.objective(x, "l2", DELTA)[0]

    task = so.NonlinearConstraint(lambda x: prob.task(x, False)[0], 0.0, 0.0, jac=lambda x: prob.task(x, True)[1],
                                  hess=lambda x, v: prob.task_curvature(x, v))
    bounds = so.LinearConstraint(G, -np.inf, g)
    t0 = time.process_time()
    res = so.minimize(fun, x0, method="trust-constr", jac=lambda x: prob.objective(x, "l2", DELTA, True)[1],
                      hess=lambda x: prob.objective(x, "l2", DELTA, True)[2], constraints=[task, bounds],
                      options={"maxiter": 3000, "gtol": 1e-10, "xtol": 1e-12})
    cpu_tc = time.process_time() - t0
    l2 = 0.5 * np.sqrt(2 * res.fun)
    print(f"scipy trust-constr  : L2 {l2:.6f}  {res.nit:4d} steps  {cpu_tc:6.2f} s of CPU  "
          f"(residual {np.abs(prob.task(res.x, False)[0]).max():.1e} m, {res.message})")


if __name__ == "__main__":
    main()
