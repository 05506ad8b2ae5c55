schema_version: 1
name: tuning_osc_limited
description: >
  Tuning the operational-space baseline osc under real actuators (issue 20): the grid of tuning_osc at
  the same nominal setting, with every run's applied torque saturated per joint at hardware.torque_limit
  = (220.3, 120, 24) N m, 1.5 x max(max |tau*_i|, |G_i(q(0))|) of the A-optimal perfect tracker, the
  limit of the servo_rate study. The same rule (report/tuning.py, select_gains): the least L2 torque norm
  over [1, 9] s subject to max |e^e| over [5, 9] s <= 1e-3 m. Without a limit the tuned gains lean on a
  start-up peak of about 1.6e5 N m; here the start-up saturates, and the damping K_d decides whether the
  arm recovers. The grid holds the unlimited selection (K_p = 3e4, K_d = 100) and reaches to K_d = 3000
  1/s, where the torque norm has flattened (within 0.3 % of the plateau, measured up to 3e4). Its
  selection is the gains of the osc case of experiments/benchmark_limited.yaml (a test checks it).
include: paper_base.yaml
base:
  controller: {kind: osc}
  hardware: {torque_limit: [220.3, 120.0, 24.0]}
grid:
  controller.K_p: [3.0e+3, 1.0e+4, 3.0e+4, 1.0e+5]
  controller.K_d: [100.0, 300.0, 1000.0, 3000.0]
