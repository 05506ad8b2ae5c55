schema_version: 1
name: worst_case_seeds
description: >
  The acceptance test of issue 23 on 10 seeds: differential evolution against random search at the same
  budget (60 evaluations, 6 generations of 10) on rho_track = 1e-3 m - max |e^e| over [0.5, 1] s, for the
  three controllers that settle within 0.25 s ((4.5), osc, jt_pd; the TSM controllers' designed time is
  about 3 s, see worst_case), over the same uncertainty set as worst_case: X_hat within (2.6), Y_hat
  within +-20 %, the true friction within Theorem 1's bounds. A 1 s horizon keeps 3600 runs affordable.
include: paper_base.yaml
base:
  simulation: {t_final: 1.0}
  evaluation: {torque_window: [0.0, 1.0], error_window: [0.5, 1.0]}
  recording: {series: [e, v], diagnostics: false, dtype: float32}
cases:
  eq4.5: {controller: {kind: zergeroglu}}
  osc: {controller: {kind: osc}}
  jt_pd: {controller: {kind: jt_pd}}
search:
  optimizer: de
  budget: 60
  population: 10
  seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
  objective: {robustness: rho_track}
  fields:
    uncertainty.X_hat: {uniform: [uncertainty.X_lower, uncertainty.X_upper]}
    uncertainty.Y_hat: {relative: 0.2}
    uncertainty.friction.d0: {uniform: [0.0, 2.0]}
    uncertainty.friction.d1: {uniform: [0.0, 2.0]}
    uncertainty.friction.d2: {uniform: [0.0, 7.0]}
    uncertainty.friction.d3: {uniform: [0.0, 3.0]}
    uncertainty.friction.d4: {uniform: [0.0, 0.2]}
