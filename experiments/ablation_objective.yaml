schema_version: 1
name: ablation_objective
description: >
  With and without the objective A, over kinematic errors X_hat = X (1 + k (+1, -1, +1)) for
  k = 0, 0.05, 0.1 and the paper's X_hat, with unit-vector (3.12) and boundary-layer (3.23) switching.
include: paper_base.yaml
grid:
  uncertainty.X_hat:
    - [0.4, 0.36, 0.3]                # k = 0: exact kinematics
    - [0.42, 0.342, 0.315]            # k = 0.05
    - [0.44, 0.324, 0.33]             # k = 0.1
    - [0.5, 0.28, 0.35]               # the paper's X_hat
cases:
  eq3.12-3.13: {controller: {kind: tsm}}
  eq3.25-3.26: {controller: {kind: tsm, objective: false}}
  eq3.13-3.23: {controller: {kind: tsm, switching: boundary_layer}}
  eq3.13-3.23-without-A: {controller: {kind: tsm, switching: boundary_layer, objective: false}}
