# A lemniscate and a set point over 4 s and over 12 s. The metric windows move with the horizon
# (zip: the i-th values go together); without them a 4 s run is a validation error, because the
# paper's windows [1, 9] s and [5, 9] s do not fit inside it.
#   tsm run examples/horizons.yaml --store store/examples.h5
schema_version: 1
name: horizons
description: >
  Controller (3.12)-(3.13) on a lemniscate and on a set point, over 4 s and 12 s, with the torque
  window [1, t_final] and the error window [t_final / 2, t_final].
include: ../experiments/paper_base.yaml
zip:
  - simulation.t_final: [4.0, 12.0]
    evaluation.torque_window: [[1.0, 4.0], [1.0, 12.0]]
    evaluation.error_window: [[2.0, 4.0], [6.0, 12.0]]
cases:
  lemniscate: {trajectory: {kind: lemniscate, center: [0.4, 0.4], a: 0.15, omega: 1.0}}
  setpoint: {trajectory: {kind: setpoint, point: [0.45, 0.35]}}
