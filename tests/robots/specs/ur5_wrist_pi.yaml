# yaml-language-server: $schema=../../../schema/fmcc-spec.schema.json
# specs/ur5_reach.yaml with a wrist_3 box of +-pi and the Euler angles seen
# from Rx(pi) (issue 28, item 4): at the working pose the tool's yaw is pi/2,
# and over wrist_3's box it turns a whole turn, so atan2's plain branch
# (-pi, pi] had its cut at wrist_3 = pi/2, inside the box: wrist_3's drive
# passed its bound by 1.19 rad. The yaw's branch is centred on its value in
# the middle of the limits' box, pi/2, which puts the cut on wrist_3's bounds
# (docs/robots.md, "Angles and their branch cut").
fmcc: 1
name: ur5_wrist_pi
description: A URDF-described UR5 reaches out with its tool, its wrist_3 boxed at +-pi, yaw pi/2 at the pose.
sample_time: 1.0e-3             # s (1 kHz)

arm_types:
  - name: ur5
    urdf:
      file: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
      base: base_link
      tip: tool0
      placement: {xyz: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
      # the tool pointing down (Rx(pi)): at the working pose roll and pitch
      # are 0, yaw pi/2
      orientation_reference: [pi, 0.0, 0.0]
      # reflected rotor inertia and torque constant: illustrative values
      # (URDF carries neither); each joint's current limit is its URDF
      # effort / 5 N m/A (150 N m -> 30 A, 28 N m -> 5.6 A)
      motor: {inertia: 0.5, torque_constant: 5.0}
      # the URDF's ranges (+-2 pi) hold the arm's singular set, so its
      # position limits are off and this spec's limits: below give the wrist
      # a box about the working pose instead (docs/robots.md, "Limits from
      # the URDF")
      limits: {position: false}
    coordinates: {x: tip_x, y: tip_y, z: tip_z, roll: tip_roll, pitch: tip_pitch, yaw: tip_yaw}

arms:
  - {name: A, type: ur5}

functions:
  - {name: tool_x, kind: position, mode: x_A, unit: m, gains: {K_p: 400.0, K_v: 40.0}, reference: 0.4869}
  - {name: tool_y, kind: position, mode: y_A, unit: m, gains: {K_p: 400.0, K_v: 40.0}, reference: 0.10915}
  - {name: tool_z, kind: position, mode: z_A, unit: m, gains: {K_p: 400.0, K_v: 40.0}, reference: 0.43186}
  - {name: tool_roll, kind: position, mode: roll_A, unit: rad, gains: {K_p: 400.0, K_v: 40.0}}
  - {name: tool_pitch, kind: position, mode: pitch_A, unit: rad, gains: {K_p: 400.0, K_v: 40.0}}
  - {name: tool_yaw, kind: position, mode: yaw_A, unit: rad, gains: {K_p: 400.0, K_v: 40.0}, reference: 1.5707963267948966}

limits:                         # the wrist's two bends keep within a box about the working pose; wrist_3 within +-pi
  - {name: wrist_1, kind: virtual_position, target: wrist_1_joint_A, lower: -1.9, upper: -1.2, priority: 1, gains: {K_p: 600.0, K_v: 70.0}, tolerance: 0.03}
  - {name: wrist_2, kind: virtual_position, target: wrist_2_joint_A, lower: -1.9, upper: -1.2, priority: 2, gains: {K_p: 600.0, K_v: 70.0}, tolerance: 0.03}
  - {name: wrist_3, kind: virtual_position, target: wrist_3_joint_A, lower: -3.141592653589793, upper: 3.141592653589793, priority: 3, gains: {K_p: 600.0, K_v: 70.0}, tolerance: 0.03}

roles:
  - name: reach
    functions: {tool_x: 1, tool_y: 2, tool_z: 3, tool_roll: 4, tool_pitch: 5, tool_yaw: 6}

observers:                      # cutoffs in rad/s
  disturbance: {enabled: true, cutoff: 300.0}
  reaction_force: {cutoff: 100.0, gravity: 9.81}
  velocity: {cutoff: 1000.0}

configuration:                  # the working pose: shoulder and elbow bent, the tool down
  nominal: {shoulder_lift_joint_A: -1.5707963267948966, elbow_joint_A: 1.5707963267948966,
            wrist_1_joint_A: -1.5707963267948966, wrist_2_joint_A: -1.5707963267948966}

simulation:
  duration: 2.0
  substeps: 5
  initial: {shoulder_lift_joint_A: -1.5707963267948966, elbow_joint_A: 1.5707963267948966,
            wrist_1_joint_A: -1.5707963267948966, wrist_2_joint_A: -1.5707963267948966}
  plant:
    gravity: 9.81               # the URDF's link masses, under gravity
    motor_defaults: {inertia_factor: 1.1, viscous: 0.5, coulomb: 0.2}
  references:                   # out 5 cm along x and back
    tool_x: 0.4869 + 0.05*min(max(t - 0.2, 0), 0.5)/0.5 - 0.05*min(max(t - 1.1, 0), 0.5)/0.5
  checks:
    - {kind: position, function: tool_x, start: 1.8, tolerance: 0.002}
    - {kind: position, function: tool_z, start: 0.1, tolerance: 0.002}
