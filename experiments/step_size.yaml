schema_version: 1
name: step_size
description: >
  Integration step = control period from 1e-3 s to 1e-6 s for all five controllers (the paper
  does not say how it discretised the loop). The steps divide the 1e-3 s recording period, so
  every run is recorded on the same grid (3e-4 and 3e-5 would not divide it).
include: paper_base.yaml
zip:
  - simulation.dt: [1.0e-3, 2.5e-4, 1.0e-4, 2.5e-5, 1.0e-5, 2.5e-6, 1.0e-6]
    simulation.control_period: [1.0e-3, 2.5e-4, 1.0e-4, 2.5e-5, 1.0e-5, 2.5e-6, 1.0e-6]
cases:
  eq3.12-3.13: {controller: {kind: tsm}}
  eq3.13-3.23: {controller: {kind: tsm, switching: boundary_layer}}
  eq3.25-3.26: {controller: {kind: tsm, objective: false}}
  eq3.29-3.30: {controller: {kind: tsm, switching: boundary_layer, velocities: differentiator}}
  eq4.5: {controller: {kind: zergeroglu}}
