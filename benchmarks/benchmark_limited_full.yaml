schema_version: 1
name: benchmark_limited_full
description: >
  experiments/benchmark_limited.yaml at full size (issue 20): the benchmark's five scenarios (the
  paper's circle, a faster circle, the lemniscate, a set point, the circle with an unknown payload) over
  32 paired samples, every run's torque saturated per joint at (220.3, 120, 24) N m; the paper's five
  controllers and osc, jt_pd at their limit-tuned and at their unlimited gains (1440 runs). Its first
  scenario's first 2 samples are experiments/benchmark_limited.yaml's runs.
include: ../experiments/paper_base.yaml
seed: 20261216
base:
  hardware: {torque_limit: [220.3, 120.0, 24.0]}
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
  osc: {controller: {kind: osc, K_p: 1.0e+4, K_d: 3000.0}}            # tuned under the limit
  jt_pd: {controller: {kind: jt_pd, K_p: 1.0e+5, K_v: 1.0e+4}}        # tuned under the limit
  osc_unlimited_gains: {controller: {kind: osc}}                      # tuned without a limit
  jt_pd_unlimited_gains: {controller: {kind: jt_pd}}
