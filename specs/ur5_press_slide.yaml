# yaml-language-server: $schema=../schema/fmcc-spec.schema.json
# Issue 28, the environment in the plant: the UR5 of ur5_table.yaml presses
# 10 N on a table, here a fixed plane of `surfaces:` touched by its tool tip,
# and slides 5 cm along x while pressing, against the table's Coulomb
# friction. fmcc's plant and MuJoCo's (a plane geom and a pad at the tip)
# both have it (docs/mujoco.md, "Surfaces").
fmcc: 1
name: ur5_press_slide
description: A URDF-described UR5 presses its tool on a table plane with 10 N and slides along it.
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
    points: {tip: [tip_x, tip_y, tip_z]}   # the point the table touches (tip_A)

arms:
  - {name: A, type: ur5}

functions:
  - {name: tool_x, kind: position, mode: x_A, unit: m, gains: {K_p: 400.0, K_v: 40.0}, reference: 0.4869}
  - {name: tool_y, kind: position, mode: y_A, unit: m, gains: {K_p: 400.0, K_v: 40.0}, reference: 0.10915}
  - {name: press, kind: force, mode: z_A, unit: m, gains: {K_f: 0.2, K_v: 30.0}}
  - {name: tool_roll, kind: position, mode: roll_A, unit: rad, gains: {K_p: 400.0, K_v: 40.0}}
  - {name: tool_pitch, kind: position, mode: pitch_A, unit: rad, gains: {K_p: 400.0, K_v: 40.0}}
  - {name: tool_yaw, kind: position, mode: yaw_A, unit: rad, gains: {K_p: 400.0, K_v: 40.0}}

limits:                         # the wrist's two bends keep within a box about the working pose
  - {name: wrist_1, kind: virtual_position, target: wrist_1_joint_A, lower: -1.9, upper: -1.2, priority: 1, gains: {K_p: 600.0, K_v: 70.0}, tolerance: 0.03}
  - {name: wrist_2, kind: virtual_position, target: wrist_2_joint_A, lower: -1.9, upper: -1.2, priority: 2, gains: {K_p: 600.0, K_v: 70.0}, tolerance: 0.03}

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
  duration: 3.0
  substeps: 5
  initial: {shoulder_lift_joint_A: -1.5707963267948966, elbow_joint_A: 1.5707963267948966,
            wrist_1_joint_A: -1.5707963267948966, wrist_2_joint_A: -1.5707963267948966}
  plant:
    gravity: 9.81
    motor_defaults: {inertia_factor: 1.1, viscous: 0.5, coulomb: 0.2}
    surfaces:                   # the table, 5 mm below the tool
      - {name: table, shape: plane, position: [0.0, 0.0, 0.42686], normal: [0.0, 0.0, 1.0],
         stiffness: 5000.0, damping: 50.0, friction: 0.3, points: [tip_A]}
  references:                   # down onto the table with 10 N from 0.2 s, then 5 cm along x
    press: -10.0*min(max(t - 0.2, 0), 0.3)/0.3
    tool_x: 0.4869 + 0.05*min(max(t - 1.0, 0), 1.0)/1.0
  checks:
    # the motors' Coulomb friction (0.2 N·m, which the controller's model
    # does not have) shows in the estimate while the joints slide: the
    # truth's push is then up to 1.5 N above the estimate's 10 N
    - {kind: force, function: press, start: 0.8, tolerance: 2.0}
    # along the slide the tool lags its ramp by K_v·v/K_p = 5 mm
    - {kind: position, function: tool_x, start: 0.1, tolerance: 0.006}
    - {kind: position, function: tool_x, start: 2.5, tolerance: 0.001}
