schema_version: 1
name: worst_case
description: >
  A falsification search over the uncertainty set of Theorem 1 (issue 23): for each of six controllers,
  differential evolution and random search (the baseline, at the same budget and seeds) look for the model
  error that makes max |e^e| over [3.5, 4] s largest, that is rho_track = 1e-3 m - max |e^e| lowest
  (rho < 0: the run falsifies the tracking claim). The decision variables are X_hat within (2.6), every
  element of Y_hat (Y_1..Y_9, d0, d1) within +-20 % of the nominal value it estimates, and the true
  friction d0..d4 within the bounds of Theorem 1 (uncertainty.bounds.friction), 19 numbers. The horizon is
  4 s, not 9 s, to afford the budget: the TSM controllers reach the tolerance by their designed time of
  about 3 s. No measurement noise: Theorem 1 assumes none, and Experiment 3's level (Wiener, 1e-3) alone
  gives max |e^e| of 2.5e-3 to 6.4e-3 m at the nominal model over [3.5, 4] s, every controller falsified
  at no search cost. Budget: 60 evaluations (6 generations of 10) x 3 seeds per optimiser and controller,
  2160 runs; the issue's 300 x 5 is 18000 runs, see docs/pipeline.md for what it costs.
include: paper_base.yaml
base:
  simulation: {t_final: 4.0}
  evaluation: {torque_window: [1.0, 4.0], error_window: [3.5, 4.0]}
  recording: {series: [e, v], diagnostics: false, dtype: float32}   # the worst case's series, small
cases:
  eq3.12-3.13: {controller: {kind: tsm}}
  eq3.13-3.23: {controller: {kind: tsm, switching: boundary_layer}}
  eq3.29-3.30: {controller: {kind: tsm, switching: boundary_layer, velocities: differentiator}}
  eq4.5: {controller: {kind: zergeroglu}}
  osc: {controller: {kind: osc}}
  jt_pd: {controller: {kind: jt_pd}}
search:
  optimizer: de
  budget: 60
  population: 10
  seeds: [1, 2, 3]
  objective: {robustness: rho_track}
  fields:
    uncertainty.X_hat: {uniform: [uncertainty.X_lower, uncertainty.X_upper]}
    uncertainty.Y_hat: {relative: 0.2}
    uncertainty.friction.d0: {uniform: [0.0, 2.0]}
    uncertainty.friction.d1: {uniform: [0.0, 2.0]}
    uncertainty.friction.d2: {uniform: [0.0, 7.0]}
    uncertainty.friction.d3: {uniform: [0.0, 3.0]}
    uncertainty.friction.d4: {uniform: [0.0, 0.2]}
