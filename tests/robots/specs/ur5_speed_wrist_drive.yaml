# yaml-language-server: $schema=../../../schema/fmcc-spec.schema.json
# FIXED (issue 28): with numerics.fallback_tolerance at its default 0.1 `make test`
# is 12 passed, 0 failed (tests/robots/test_fallback_conditioning.py). What follows
# is what it did at 1e-2, the default before (docs/design-choices.md, "Linear algebra").
# A REPRODUCER, not an example (issue 28): ur5_track_speed_wrists.yaml reduced to
# a UR5 at rest (no reference moves) with two limits, base_speed (motor_velocity,
# +-0.15 rad/s on shoulder_pan_joint_A) and wrist_2 (virtual_position [-1.9, -1.2]).
# `fmcc check` exit 0, `fmcc simulate` 0 failed (no limit engages), `make test`
# 10 passed, 2 failed:
#   FAIL limit wrist_2 driven into its bound: engaged in 1 of 1 roles, worst
#   excursion 0.00552 (tolerance 0.03), 1899 fallback mismatches in 1982 steps
#   (and 83 marginal answers off the table), the first at t = 1.351 s in role
#   track, limit wrist_2 displaced tool_yaw, the table says tool_pitch
#   FAIL limit base_speed held in every limit drive: worst excursion 0.39 beyond
#   its bound, tolerance 0.02, in the drive of limit wrist_2, 0.781 s into it,
#   at t = 1.281 s in role track, displacing tool_x; past its tolerance in 1 of 1 drives
# ur5_reach's wrist_2 box alone passes its drive; the speed limit's presence
# makes the wrist_2 drive turn the base joint at 0.54 rad/s, which the engaged
# speed limit does not stop (velocity limits are not slowed, docs/robots.md).
fmcc: 1
name: ur5_speed_wrist_drive
description: A UR5 at rest with a base-joint speed limit and a wrist_2 box; its wrist_2 drive breaks the speed limit.
sample_time: 1.0e-3

arm_types:
  - name: ur5
    urdf:
      file: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
      base: base_link
      tip: tool0
      # the base turned 90 degrees: the arm reaches out along world y, the belt runs along x
      placement: {xyz: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, pi/2]}
      # the tool pointing down at the working pose: Rz(pi/2)·Rz(-pi/2)·Rx(pi) = Rx(pi)
      orientation_reference: [pi, 0.0, 0.0]
      motor: {inertia: 0.5, torque_constant: 5.0}
      limits: {position: false}   # the URDF's +-2 pi ranges hold the singular set (docs/robots.md)
    coordinates: {x: tip_x, y: tip_y, z: tip_z, roll: tip_roll, pitch: tip_pitch, yaw: tip_yaw}

arms:
  - {name: A, type: ur5}

functions:
  - {name: tool_x, kind: position, mode: x_A, unit: m, gains: {K_p: 400.0, K_v: 40.0}, reference: -0.10915}
  - {name: tool_y, kind: position, mode: y_A, unit: m, gains: {K_p: 400.0, K_v: 40.0}, reference: 0.4869}
  - {name: tool_z, kind: position, mode: z_A, unit: m, gains: {K_p: 400.0, K_v: 40.0}, reference: 0.43186}
  - {name: tool_roll, kind: position, mode: roll_A, unit: rad, gains: {K_p: 400.0, K_v: 40.0}}
  - {name: tool_pitch, kind: position, mode: pitch_A, unit: rad, gains: {K_p: 400.0, K_v: 40.0}}
  - {name: tool_yaw, kind: position, mode: yaw_A, unit: rad, gains: {K_p: 400.0, K_v: 40.0}}

limits:
  - {name: base_speed, kind: motor_velocity, target: shoulder_pan_joint_A, lower: -0.15, upper: 0.15, priority: 1, gains: {K_v: 70.0}, tolerance: 0.02}
  - {name: wrist_2, kind: virtual_position, target: wrist_2_joint_A, lower: -1.9, upper: -1.2, priority: 3, gains: {K_p: 600.0, K_v: 70.0}, tolerance: 0.03}

roles:
  - name: track
    functions: {tool_z: 1, tool_roll: 2, tool_pitch: 3, tool_yaw: 4, tool_y: 5, tool_x: 6}

observers:
  disturbance: {enabled: true, cutoff: 300.0}
  reaction_force: {cutoff: 100.0, gravity: 9.81}
  velocity: {cutoff: 1000.0}

configuration:
  nominal: {shoulder_lift_joint_A: -1.5707963267948966, elbow_joint_A: 1.5707963267948966,
            wrist_1_joint_A: -1.5707963267948966, wrist_2_joint_A: -1.5707963267948966}

simulation:
  duration: 4.6
  substeps: 5
  initial: {shoulder_lift_joint_A: -1.5707963267948966, elbow_joint_A: 1.5707963267948966,
            wrist_1_joint_A: -1.5707963267948966, wrist_2_joint_A: -1.5707963267948966}
  plant:
    gravity: 9.81
    motor_defaults: {inertia_factor: 1.1, viscous: 0.5, coulomb: 0.2}
  references:                   # the part passes at 0.1 m/s along x from 0.2 s to 2.2 s
    tool_x: -0.10915
  checks:
    # the height and the tool's sideways position are kept while the limit holds the base
    - {kind: position, function: tool_z, start: 0.1, tolerance: 0.002}
    - {kind: position, function: tool_y, start: 0.1, tolerance: 0.002}
    # the displaced tracking lags the part and catches up once it stops (2.2 s)
    - {kind: position, function: tool_x, start: 4.1, tolerance: 0.002}
