schema_version: 1
name: ablation_noise
description: >
  White measurement noise at five levels, five seeds each, for (3.29)-(3.30) and for the
  baseline (4.5) with Levant differentiators for qd.
include: paper_base.yaml
grid:
  uncertainty.noise.std: [1.0e-6, 1.0e-5, 1.0e-4, 1.0e-3, 1.0e-2]
base:
  uncertainty: {noise: {kind: white, std: 0.0}}
replicates: 5
seed: 20261213
cases:
  eq3.29-3.30: {controller: {kind: tsm, switching: boundary_layer, velocities: differentiator}}
  eq4.5: {controller: {kind: zergeroglu, velocities: differentiator}}
