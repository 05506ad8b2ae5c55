schema_version: 1
name: worst_case_seeds_cmaes
description: >
  The acceptance test of issue 23 on 10 seeds with CMA-ES (the cma package: pip install
  'tsm-pipeline[search]'): CMA-ES against random search at the same budget (60 evaluations, 6 generations
  of 10) on rho_track = 1e-3 m - max |e^e| over [0.5, 1] s, for the three controllers that settle within
  0.25 s ((4.5), osc, jt_pd), over the uncertainty set of worst_case. worst_case_seeds is the same study with
  differential evolution; the random-search runs of the two are the same runs, stored once.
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
  optimizer: cmaes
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
