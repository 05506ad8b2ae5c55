schema_version: 1
name: exp2
description: >
  Experiment 2 (Section 4): the boundary-layer TSM controller with Levant differentiators,
  (3.29)-(3.30), against the robust baseline of Zergeroglu et al., (4.5), with exact Y_hat.
include: paper_base.yaml
cases:
  eq3.29-3.30: {controller: {kind: tsm, switching: boundary_layer, velocities: differentiator}}
  eq4.5: {controller: {kind: zergeroglu}}
