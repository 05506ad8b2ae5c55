schema_version: 1
name: ablation_epsilon
description: >
  The boundary-layer width epsilon of (3.23), which the paper does not give, over six decades.
include: paper_base.yaml
grid:
  controller.epsilon: [1.0e-4, 1.0e-3, 1.0e-2, 1.0e-1, 1.0, 10.0]
cases:
  eq3.13-3.23: {controller: {kind: tsm, switching: boundary_layer}}
