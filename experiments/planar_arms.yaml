schema_version: 1
name: planar_arms
description: >
  The TSM law and the task-space baselines osc and jt_pd on planar arms of n = 3, 4, 5 and 7 joints (r = n - 2 =
  1, 2, 3, 5 degrees of redundancy) on the generic serial core, beside the closed-form 3R of the same parameters;
  the paper's circle, gains and bounds; each arm a chain of uniform rods of 7.5 kg/m reaching 1.06 m, like the
  paper's arm, under the paper's kinematic error pattern X_hat = X (1.25, 0.778, 1.167, 1.25, ...); exact
  velocities, no noise (what the generic loop covered when the study was set up; it now also runs (4.5), noise,
  the differentiators and the hardware effects, which this study leaves out to keep its runs). The bounds of
  Theorem 1 are the paper's printed values, given explicitly (uncertainty.bounds:
  {}, every arm's default): the bounds computed for the arm (uncertainty.bounds: computed, sim.bounds_estimate)
  give gains c/a (V + W + c') some 1e3 times larger, with which the explicit switchings (3.12), (3.23) diverge
  at the first steps at dt = 1e-5 (docs/interpretation.md, "Theorem 1's bounds for a new arm").
# Per arm: four TSM variants (objective on/off x unit-vector (3.12) / boundary-layer (3.23) switching) and the
# task-space baselines osc and jt_pd at their tuned gains (their model terms from the true links, as Y_hat null).
grid:
  controller:
    - {kind: tsm}
    - {kind: tsm, switching: boundary_layer}
    - {kind: tsm, objective: false}
    - {kind: tsm, objective: false, switching: boundary_layer}
    - {kind: osc}
    - {kind: jt_pd}
base:
  uncertainty: {bounds: {}}   # the paper's printed bounds (ModelBounds' defaults) on every arm
cases:
  closed-form-3R:   # the paper's arm, closed-form kernels, with the 3R's physical parameters
    robot:
      X: [0.4, 0.36, 0.3]
      dynamics: {kind: physical, masses: [3.0, 2.7, 2.25], com: [0.2, 0.18, 0.15], inertias: [0.04, 0.02916, 0.016875]}
    uncertainty: {X_hat: [0.5, 0.28, 0.35], X_lower: [0.28, 0.252, 0.21], X_upper: [0.56, 0.504, 0.42]}
  generic-3R:
    robot:
      kind: planar
      links:
        - {length: 0.4, mass: 3.0, com: 0.2, inertia: 0.04}
        - {length: 0.36, mass: 2.7, com: 0.18, inertia: 0.02916}
        - {length: 0.3, mass: 2.25, com: 0.15, inertia: 0.016875}
    uncertainty: {X_hat: [0.5, 0.28, 0.35]}
  generic-4R:
    robot:
      kind: planar
      links:
        - {length: 0.4, mass: 3.0, com: 0.2, inertia: 0.04}
        - {length: 0.3, mass: 2.25, com: 0.15, inertia: 0.016875}
        - {length: 0.2, mass: 1.5, com: 0.1, inertia: 0.005}
        - {length: 0.16, mass: 1.2, com: 0.08, inertia: 0.00256}
    uncertainty: {X_hat: [0.5, 0.23334, 0.23334, 0.2]}
  generic-5R:
    robot:
      kind: planar
      links:
        - {length: 0.3, mass: 2.25, com: 0.15, inertia: 0.016875}
        - {length: 0.25, mass: 1.875, com: 0.125, inertia: 0.0097656}
        - {length: 0.2, mass: 1.5, com: 0.1, inertia: 0.005}
        - {length: 0.16, mass: 1.2, com: 0.08, inertia: 0.00256}
        - {length: 0.15, mass: 1.125, com: 0.075, inertia: 0.0021094}
    uncertainty: {X_hat: [0.375, 0.19445, 0.23334, 0.2, 0.11667]}
  generic-7R:
    robot:
      kind: planar
      links:
        - {length: 0.25, mass: 1.875, com: 0.125, inertia: 0.0097656}
        - {length: 0.2, mass: 1.5, com: 0.1, inertia: 0.005}
        - {length: 0.16, mass: 1.2, com: 0.08, inertia: 0.00256}
        - {length: 0.14, mass: 1.05, com: 0.07, inertia: 0.001715}
        - {length: 0.12, mass: 0.9, com: 0.06, inertia: 0.00108}
        - {length: 0.1, mass: 0.75, com: 0.05, inertia: 0.000625}
        - {length: 0.09, mass: 0.675, com: 0.045, inertia: 0.0004556}
    uncertainty: {X_hat: [0.3125, 0.15556, 0.18667, 0.175, 0.09334, 0.11667, 0.1125]}
