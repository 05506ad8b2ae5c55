schema_version: 1
name: tuning_jt_pd_limited
description: >
  Tuning the approximate-Jacobian transpose baseline jt_pd under real actuators (issue 20): its grid at
  the nominal setting of tuning_jt_pd, with every run's applied torque saturated per joint at
  hardware.torque_limit = (220.3, 120, 24) N m (the limit of the servo_rate study and of
  tuning_osc_limited). The same rule (report/tuning.py, select_gains). At the unlimited selection
  (K_p = 1e5 N/m, K_v = 300 N s/m) the saturated start-up throws the arm onto another posture and
  max |e^e| stays near 1.5 m; more task damping recovers it. The grid reaches K_v = 1e4 N s/m, where
  the torque norm has flattened (168.3 against 168.2 at 3e4, measured). Its selection is the gains of
  the jt_pd case of experiments/benchmark_limited.yaml (a test checks it).
include: paper_base.yaml
base:
  controller: {kind: jt_pd}
  hardware: {torque_limit: [220.3, 120.0, 24.0]}
grid:
  controller.K_p: [1.0e+4, 3.0e+4, 1.0e+5, 3.0e+5]
  controller.K_v: [300.0, 1000.0, 3000.0, 10000.0]
