# yaml-language-server: $schema=../../../schema/fmcc-spec.schema.json
# FIXED (issue 28) in two steps: with numerics.fallback_tolerance at its default
# 0.1 `make test` was 15 passed, 1 failed, base_speed 0.043 past its bound (not
# 0.204): the speed limit released where the task alone would slow the base but
# the wrist's substitution sped it up. A release now also asks the solution
# without the limit (docs/design-choices.md, "Performance limits"): 16 passed,
# 0 failed. What follows is what it did at 1e-2.
# KEPT OUT OF specs/ (issue 28): specs/ur5_track_speed.yaml with ur5_reach's
# two wrist boxes added (wrist_1, wrist_2 in [-1.9, -1.2], priorities 2, 3).
# `fmcc check` exit 0 and `fmcc simulate` 0 failed (the scenario never
# reaches the wrist boxes), but `make test` is 15 passed, 1 failed:
#   FAIL limit base_speed held in every limit drive: worst excursion 0.204
#   beyond its bound, tolerance 0.02, in the drive of limit wrist_2, 0.786 s
#   into it, at t = 1.286 s in role track, displacing tool_x; past its
#   tolerance in 2 of 2 drives
# and `simulate --plant mujoco --drives` fails the same line (0.205), so it
# is not the plant. The speed limit holds to 0.0037 rad/s in the scenario;
# K_v 200 instead of 70 still leaves 0.154 in the drives. The drives of the
# wrists' position limits carry the base joint at about 0.35 rad/s past a
# 0.15 rad/s limit that is engaged: the tool's, not this spec's (reported).
# A UR5 (the URDF of example-robot-data, docs/robots.md) tracks a part on a
# conveyor. The robot stands beside the belt, turned 90 degrees about z, so
# that the belt's direction (world x) sweeps its base joint: following the
# part at 0.1 m/s for 2 s turns the base joint at about 0.2 rad/s. A speed
# limit of 0.15 rad/s on the base joint (a performance limit, above every
# task function) engages during the tracking and displaces a function.
fmcc: 1
name: ur5_track_speed_wrists
description: A URDF-described UR5 follows a part on a conveyor under a base-joint speed limit.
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
  - {name: wrist_1, kind: virtual_position, target: wrist_1_joint_A, lower: -1.9, upper: -1.2, priority: 2, gains: {K_p: 600.0, K_v: 70.0}, tolerance: 0.03}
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
  duration: 4.0
  substeps: 5
  initial: {shoulder_lift_joint_A: -1.5707963267948966, elbow_joint_A: 1.5707963267948966,
            wrist_1_joint_A: -1.5707963267948966, wrist_2_joint_A: -1.5707963267948966}
  plant:
    gravity: 9.81
    motor_defaults: {inertia_factor: 1.1, viscous: 0.5, coulomb: 0.2}
  references:                   # the part passes at 0.1 m/s along x from 0.2 s to 2.2 s
    tool_x: -0.10915 + 0.1*min(max(t - 0.2, 0), 2.0)
  checks:
    # the height and the tool's sideways position are kept while the limit holds the base
    - {kind: position, function: tool_z, start: 0.1, tolerance: 0.002}
    - {kind: position, function: tool_y, start: 0.1, tolerance: 0.002}
    # the displaced tracking lags the part and catches up once it stops (2.2 s)
    - {kind: position, function: tool_x, start: 3.5, tolerance: 0.002}
