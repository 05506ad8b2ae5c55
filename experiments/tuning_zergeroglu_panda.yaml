schema_version: 1
name: tuning_zergeroglu_panda
description: >
  Fair tuning of the robust baseline (4.5) (Zergeroglu et al.) on the Franka Panda (issue 22), in the setting of
  experiments/panda.yaml: the paper's circle lifted into the horizontal plane through the hand's start position
  (radius 0.15 m, 1 rad/s), the exact model, a 1 kHz control loop over an RK4 plant at 5e-5 s, the URDF's torque
  limits, positions and task errors differentiated (the implicit Levant differentiators, as the TSM's) and the
  implicit robust term v_R. A grid over its two main gains K [N m s/rad] and alpha [1/s]; the null-space gain and
  the robust term's bound keep the paper's values. The paper's K = 245 puts the command at a torque limit for
  more than half of the run on this arm. The tuned gains minimise the L2 torque norm over [1, 9] s subject to
  max |e^e| over [5, 9] s <= 1e-3 m (report/tuning.py, select_gains); they are the eq4.5+implicit case's gains in
  experiments/panda.yaml (a test checks it).
base:
  robot: {kind: urdf, model: panda}
  trajectory: {kind: circle3d, center: [0.45687089849884954, 0.0, 0.48687564566018804], normal: [0.0, 0.0, 1.0],
               radius: 0.15, omega: 1.0, phase: 3.141592653589793}
  simulation: {t_final: 9.0, dt: 5.0e-5, control_period: 1.0e-3}
  hardware: {torque_limit: urdf}
  recording: {series: [e, v], diagnostics: false, dtype: float32}
  controller: {kind: zergeroglu, robust_term: implicit, velocities: differentiator,
               differentiator: {discretization: implicit}}
grid:
  controller.K: [1.0, 3.0, 10.0, 30.0, 100.0, 245.0]
  controller.alpha: [50.0, 100.0, 200.0, 374.5, 600.0, 1000.0, 2000.0]
