schema_version: 1
name: benchmark_full
description: >
  Every controller on five scenarios over a small paired Monte Carlo of the uncertainty set (issue 11,
  item 5): the paper's five controllers, osc and jt_pd at their tuned gains, on the paper's circle (4.6),
  a faster circle (omega = 2 rad/s), the lemniscate of Gerono, a set point (p_d(0) of the circle) and the
  circle with a payload (+20 % on Y_3, Y_5, Y_6, Y_9, the terms of the last link's mass distribution)
  that the controllers' model does not know (Y_hat = the nominal Y, perturbed like the others). Each
  sample draws X_hat uniformly in [X_lower, X_upper] of (2.6), every element of Y_hat (Y_1..Y_9, d0,
  d1) within +-20 % of the value it estimates, and the true Coulomb friction d2 from N(5, 0.5)
  truncated at 0; every controller and scenario sees the same draws. This is the full
  benchmark, 32 samples (1120 runs); experiments/benchmark.yaml is the same study with its first 2.
include: ../experiments/paper_base.yaml
seed: 20261216
sample:
  n: 32
  paired: true
  fields:
    uncertainty.X_hat: {uniform: [uncertainty.X_lower, uncertainty.X_upper]}
    uncertainty.Y_hat: {relative: 0.2}
    uncertainty.friction.d2: {normal: [5.0, 0.5]}
zip:
  - trajectory:
      - {kind: circle, center: [0.4, 0.4], radius: 0.15, omega: 1.0}
      - {kind: circle, center: [0.4, 0.4], radius: 0.15, omega: 2.0}
      - {kind: lemniscate, center: [0.4, 0.4], a: 0.15, omega: 1.0}
      - {kind: setpoint, point: [0.55, 0.4]}
      - {kind: circle, center: [0.4, 0.4], radius: 0.15, omega: 1.0}
    robot.dynamics.Y:
      - [7.7, 2.4, 0.4, 2.6, 1.3, 1.2, 128.0, 64.0, 16.0]
      - [7.7, 2.4, 0.4, 2.6, 1.3, 1.2, 128.0, 64.0, 16.0]
      - [7.7, 2.4, 0.4, 2.6, 1.3, 1.2, 128.0, 64.0, 16.0]
      - [7.7, 2.4, 0.4, 2.6, 1.3, 1.2, 128.0, 64.0, 16.0]
      - [7.7, 2.4, 0.48, 2.6, 1.56, 1.44, 128.0, 64.0, 19.2]
    uncertainty.Y_hat:
      - null
      - null
      - null
      - null
      - [7.7, 2.4, 0.4, 2.6, 1.3, 1.2, 128.0, 64.0, 16.0, 2.0, 2.0]
cases:
  eq3.12-3.13: {controller: {kind: tsm}}
  eq3.25-3.26: {controller: {kind: tsm, objective: false}}
  eq3.13-3.23: {controller: {kind: tsm, switching: boundary_layer}}
  eq3.29-3.30: {controller: {kind: tsm, switching: boundary_layer, velocities: differentiator}}
  eq4.5: {controller: {kind: zergeroglu}}
  osc: {controller: {kind: osc}}
  jt_pd: {controller: {kind: jt_pd}}
