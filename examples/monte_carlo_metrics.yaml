# A paired Monte Carlo that stores metrics only (issue 13): no time series, no diagnostics, so a study of
# 10^4 runs stays small (13 kB per run on disk). The metrics are computed from the full recorded grid
# before anything is dropped, so they are the same as with the default recording; only the figures
# against time are skipped (the report says so). Raise sample.n for a real study (5000 gives 10^4 runs).
#   tsm run examples/monte_carlo_metrics.yaml --store store/examples.h5
schema_version: 1
name: monte_carlo_metrics
description: >
  Eight paired draws of X_hat in [X_lower, X_upper], Y_hat within +-20 % and the Coulomb friction d2 from
  N(5, 0.5) for (3.13), (3.23) and the baseline (4.5), storing their metrics only.
include: ../experiments/paper_base.yaml
base:
  recording: {series: none, diagnostics: false}   # metrics only; e.g. {series: [e, v], dtype: float32} keeps two
seed: 13
sample:
  n: 8
  paired: true
  fields:
    uncertainty.X_hat: {uniform: [uncertainty.X_lower, uncertainty.X_upper]}
    uncertainty.Y_hat: {relative: 0.2}
    uncertainty.friction.d2: {normal: [5.0, 0.5]}
cases:
  eq3.13-3.23: {controller: {kind: tsm, switching: boundary_layer}}
  eq4.5: {controller: {kind: zergeroglu}}
report:
  - {x: case, y: metrics.max_abs_ee, kind: box}
