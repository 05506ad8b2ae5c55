schema_version: 1
name: benchmark_limited
description: >
  The benchmark under real actuators (issue 20): every run's applied torque is saturated per joint at
  hardware.torque_limit = (220.3, 120, 24) N m, the limit of the servo_rate study. The paper's five
  controllers, and the baselines osc and jt_pd twice: at the gains tuned under this limit
  (experiments/tuning_osc_limited.yaml, tuning_jt_pd_limited.yaml) and at the gains tuned without
  one (the schema's defaults). The paper's circle (4.6) over the same paired draws as
  experiments/benchmark.yaml (same seed and sample block): X_hat uniform in [X_lower, X_upper] of (2.6),
  Y_hat within +-20 % of the truth, d2 from N(5, 0.5). 2 samples keep `make report` short;
  benchmarks/benchmark_limited_full.yaml runs the five scenarios of the benchmark over 32 (its circle's
  first 2 samples are these runs). The report sets its scorecard beside the benchmark's.
include: paper_base.yaml
seed: 20261216
base:
  hardware: {torque_limit: [220.3, 120.0, 24.0]}
sample:
  n: 2
  paired: true
  fields:
    uncertainty.X_hat: {uniform: [uncertainty.X_lower, uncertainty.X_upper]}
    uncertainty.Y_hat: {relative: 0.2}
    uncertainty.friction.d2: {normal: [5.0, 0.5]}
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
