# yaml-language-server: $schema=../../../schema/fmcc-spec.schema.json
# Issue 28, item 1: a UR5 (the URDF of example-robot-data) presses its tool
# on a table. The table is a one-sided spring on the tool's height z_A, a
# mode that is not linear in the motors. fmcc's own plant has it; MuJoCo's
# plant has no faithful model of it, so `compile` leaves the MuJoCo model
# out (NAME.mujoco-unavailable.txt says why) and only `simulate --plant
# mujoco` refuses, located at the spring (docs/mujoco.md, "Springs").
fmcc: 1
name: ur5_table
description: A URDF-described UR5 presses its tool on a table with 10 N.
sample_time: 1.0e-3

arm_types:
  - name: ur5
    urdf:
      file: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
      base: base_link
      tip: tool0
      placement: {xyz: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
      # the tool pointing down at the nominal pose: its Euler angles are 0
      # there, far from their singularity (docs/robots.md)
      orientation_reference: [pi, 0.0, -pi/2]
      motor: {inertia: 0.5, torque_constant: 5.0}
      limits: {position: false}
    coordinates: {x: tip_x, y: tip_y, z: tip_z, roll: tip_roll, pitch: tip_pitch, yaw: tip_yaw}

arms:
  - {name: A, type: ur5}

functions:
  - {name: tool_x, kind: position, mode: x_A, unit: m, gains: {K_p: 400.0, K_v: 40.0}, reference: 0.4869}
  - {name: tool_y, kind: position, mode: y_A, unit: m, gains: {K_p: 400.0, K_v: 40.0}, reference: 0.10915}
  - {name: press, kind: force, mode: z_A, unit: m, gains: {K_f: 0.2, K_v: 30.0}}
  - {name: tool_roll, kind: position, mode: roll_A, unit: rad, gains: {K_p: 400.0, K_v: 40.0}}
  - {name: tool_pitch, kind: position, mode: pitch_A, unit: rad, gains: {K_p: 400.0, K_v: 40.0}}
  - {name: tool_yaw, kind: position, mode: yaw_A, unit: rad, gains: {K_p: 400.0, K_v: 40.0}}

roles:
  - name: press
    functions: {tool_x: 1, tool_y: 2, press: 3, tool_roll: 4, tool_pitch: 5, tool_yaw: 6}

observers:
  disturbance: {enabled: true, cutoff: 300.0}
  reaction_force: {cutoff: 100.0, gravity: 9.81}
  velocity: {cutoff: 1000.0}

configuration:                  # shoulder and elbow bent, the tool pointing down
  nominal: {shoulder_lift_joint_A: -1.5707963267948966, elbow_joint_A: 1.5707963267948966,
            wrist_1_joint_A: -1.5707963267948966, wrist_2_joint_A: -1.5707963267948966}

simulation:
  duration: 2.0
  substeps: 5
  initial: {shoulder_lift_joint_A: -1.5707963267948966, elbow_joint_A: 1.5707963267948966,
            wrist_1_joint_A: -1.5707963267948966, wrist_2_joint_A: -1.5707963267948966}
  plant:
    gravity: 9.81
    motor_defaults: {inertia_factor: 1.1, viscous: 0.5, coulomb: 0.2}
    springs:                    # the table, 5 mm below the tool
      - {name: table, mode: z_A, rest: 0.42686, stiffness: 5000.0, damping: 50.0}
  references:                   # down onto the table with 10 N from 0.2 s
    press: -10.0*min(max(t - 0.2, 0), 0.3)/0.3
  checks:
    - {kind: force, function: press, start: 1.2, tolerance: 1.0}
    - {kind: position, function: tool_x, start: 0.1, tolerance: 0.002}
