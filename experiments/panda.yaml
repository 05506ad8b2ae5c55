schema_version: 1
name: panda
description: >
  A real redundant arm (issue 22): the 7-DOF Franka Panda of example-robot-data's URDF (fingers locked, the
  hand's tool centre point panda_hand_tcp as the end effector, position task m = 3, r = 4), on four paths:
  (a) the paper's circle (radius 0.15 m, 1 rad/s) lifted into the horizontal plane through the hand's start
  position; (b) a figure-8 after Nakanishi et al. (2008), 0.2 m wide and 0.1 m high in the vertical plane
  normal to the base x axis through the start position, period 2 s; (c) near a singularity: from a stretched
  posture (joint 4 at -0.497 rad, 0.03 rad from the straight elbow) where sigma_min(j) = 5.6e-3, a vertical
  circle of 0.15 m inside the reach, tangent to its sphere (about joint 2) at the start; (d) towards joint
  4's lower limit: a vertical circle of 0.21 m below the start position, along which the elbow folds to
  within 0.1 rad of -3.0718 rad. Each under the URDF's torque limits (87 N m on joints 1-4, 12 N m on 5-7), a 1 kHz control loop over an RK4 plant at 5e-5 s, and a paired Monte
  Carlo of the controllers' model error: each link's mass, centre of mass and inertia off by up to +-20 %, each
  joint placement off by up to +-2 mm in x, y and z (the same draws for every controller and path). The TSM
  controllers use the implicit switching (Acary-Brogliato) with exact velocities ((3.13),(3.23)) or with the
  implicit Levant differentiators ((3.29)-(3.30)); the baselines osc and jt_pd get the same differentiators and
  their gains from experiments/tuning_osc_panda.yaml and tuning_jt_pd_panda.yaml. The robust baseline (4.5)
  (Zergeroglu et al.) gets the same differentiators, the implicit robust term and its gains K, alpha from
  experiments/tuning_zergeroglu_panda.yaml (the paper's K = 245 holds the command at a torque limit for more than
  half of a run on this arm).
seed: 20261221
base:
  robot: {kind: urdf, model: panda}
  simulation: {t_final: 9.0, dt: 5.0e-5, control_period: 1.0e-3}
  hardware: {torque_limit: urdf}
  recording: {series: [q, e, v], diagnostics: false, dtype: float32}
sample:
  n: 4
  paired: true
  fields:
    uncertainty.inertial_error.mass: {uniform: [-0.2, 0.2]}
    uncertainty.inertial_error.com: {uniform: [-0.2, 0.2]}
    uncertainty.inertial_error.inertia: {uniform: [-0.2, 0.2]}
    uncertainty.placement_offsets: {uniform: [-0.002, 0.002]}
zip:
  - trajectory:
      - {kind: circle3d, center: [0.45687089849884954, 0.0, 0.48687564566018804], normal: [0.0, 0.0, 1.0],
         radius: 0.15, omega: 1.0, phase: 3.141592653589793}
      - {kind: figure8, center: [0.30687089849884954, 0.0, 0.48687564566018804], normal: [1.0, 0.0, 0.0],
         a: 0.1, b: 0.05, omega: 3.141592653589793}
      - {kind: circle3d, center: [0.5873176530059079, 0.0, 0.8722367947904269], normal: [0.0, 1.0, 0.0],
         radius: 0.15, omega: 1.0, phase: -0.7427444804357107}
      - {kind: circle3d, center: [0.30687089849884954, 0.0, 0.27687564566018804], normal: [0.0, 1.0, 0.0],
         radius: 0.21, omega: 1.0, phase: -1.5707963267948966}
    robot.q0:
      - null
      - null
      - [0.0, 0.553, 0.0, -0.497, 0.0, 2.957, 0.785]
      - null
cases:
  eq3.13-3.23+implicit: {controller: {kind: tsm, switching: implicit}}
  eq3.29-3.30+implicit:
    controller: {kind: tsm, switching: implicit, velocities: differentiator,
                 differentiator: {discretization: implicit}}
  osc:
    controller: {kind: osc, velocities: differentiator, differentiator: {discretization: implicit},
                 K_p: 1.0e+5, K_d: 100.0}
  eq4.5+implicit:
    controller: {kind: zergeroglu, robust_term: implicit, velocities: differentiator,
                 differentiator: {discretization: implicit}, K: 3.0, alpha: 1000.0}
  jt_pd:
    controller: {kind: jt_pd, velocities: differentiator, differentiator: {discretization: implicit},
                 K_p: 1.0e+5, K_v: 300.0}
