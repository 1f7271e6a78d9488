# yaml-language-server: $schema=../../../schema/fmcc-spec.schema.json
# FIXED (issue 28): with numerics.fallback_tolerance at its default 0.1 `make test`
# is 43 passed, 0 failed. What follows is what it did at 1e-2, the default before
# (docs/design-choices.md, "Linear algebra").
# KEPT OUT OF specs/ (issue 28): specs/ur5_pair_carry.yaml with a box on the
# base joints too (pan: shoulder_pan_joint_A/B in [-0.5, 0.5], priority 1, 2)
# instead of excluding their URDF limit. `fmcc check` exit 0, `fmcc simulate` 0
# failed, `make test` 33 passed, 10 failed: in the base joints' drives (approach
# role) other limits, engaged, pass their bounds far beyond their tolerance 0.03:
#   FAIL limit elbow_elbow_joint_B held in every limit drive: worst excursion
#   0.29 beyond its bound, tolerance 0.03, in the drive of limit
#   pan_shoulder_pan_joint_B, 2.69 s into it, at t = 3.191 s in role approach,
#   displacing bar_roll; past its tolerance in 1 of 16 drives
#   (and lift_A 0.146, lift_B 0.0899, elbow_A 0.203, wrist_1_A/B 0.0837,
#   wrist_2_A/B 0.056, wrist_3_A/B 0.0466, all in pan_A's or pan_B's drive)
# With the tools' poses held the base joint can move only by moving the bar, so
# this limit is out of reach as the Panda's joint 1 is (docs/robots.md) and the
# spec in specs/ excludes it; but limits engaged 0.2-0.3 rad past their bounds
# are the drive's, not this spec's (reported). The same spec with the bases at
# x0 = -+0.10915 (the tools 1.4 cm off the bar's centreline) passes 43 of 43.
# Two Universal Robots UR5 (the URDF of example-robot-data, docs/robots.md)
# face each other across a 30 cm bar and carry it between their tools: 12
# motors, 12 functions per role, designed as Table I is. The squeeze presses
# along the line between the tools (the difference mode y_A - y_B); the
# tools' relative position and orientation are held rigidly; the bar's pose
# is the tools' mean (the common mode), its orientation held, its height and
# its sideways position tracked. Roles: approach (the span closes to 2 mm
# from the bar's ends), carry (squeeze, lift 5 cm, then 5 cm sideways along x).
fmcc: 1
name: ur5_pair_carry_pan_box
description: Two URDF-described UR5 arms squeeze a bar between their tools, lift it 5 cm and move it 5 cm sideways.
sample_time: 1.0e-3

arm_types:
  - name: ur5
    parameters: [x0, y0, yaw0]
    urdf:
      file: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
      base: base_link
      tip: tool0
      placement: {xyz: [x0, y0, 0.0], rpy: [0.0, 0.0, yaw0]}
      # the tool pointing down at the working pose, as in ur5_reach, turned by the base's yaw
      orientation_reference: [pi, 0.0, yaw0 - pi/2]
      motor: {inertia: 0.5, torque_constant: 5.0}
      # the URDF's position limits are on (the default), but its ranges (+-2 pi, the
      # elbow +-pi) hold the singular set (worst sigma_min 0.00023 over them, exit 1):
      # the spec's boxes below, about the working pose, replace every one of them
      # (docs/robots.md, "Limits from the URDF"); the current limits are the URDF's efforts
    points:
      tool: [tip_x, tip_y, tip_z]
    coordinates: {x: tip_x, y: tip_y, z: tip_z, roll: tip_roll, pitch: tip_pitch, yaw: tip_yaw}

arms:                           # the bases 1.29 m apart on y, offset in x so that both tools are at x = 0
  - {name: A, type: ur5, parameters: {x0: -0.123138, y0: 0.6469, yaw0: -1.5707963267948966}}
  - {name: B, type: ur5, parameters: {x0: 0.123138, y0: -0.6469, yaw0: 1.5707963267948966}}

functions:
  - {name: squeeze, kind: grasping, mode: y_A - y_B, unit: m, gains: {K_f: 0.3, K_v: 40.0}, reference: -20.0}  # ur5_pair_carry's since issue 29 (Ms 8 at 1.5)
  - {name: span, kind: position, mode: y_A - y_B, unit: m, gains: {K_p: 400.0, K_v: 40.0}, reference: 0.32}
  - {name: rel_x, kind: rigid_coupling, mode: x_A - x_B, unit: m, gains: {K_p: 400.0, K_v: 40.0}}
  - {name: rel_z, kind: rigid_coupling, mode: z_A - z_B, unit: m, gains: {K_p: 400.0, K_v: 40.0}}
  - {name: rel_roll, kind: rigid_coupling, mode: roll_A - roll_B, unit: rad, gains: {K_p: 400.0, K_v: 40.0}}
  - {name: rel_pitch, kind: rigid_coupling, mode: pitch_A - pitch_B, unit: rad, gains: {K_p: 400.0, K_v: 40.0}}
  - {name: rel_yaw, kind: rigid_coupling, mode: yaw_A - yaw_B, unit: rad, gains: {K_p: 400.0, K_v: 40.0}}
  - {name: bar_x, kind: position, mode: (x_A + x_B)/2, unit: m, gains: {K_p: 400.0, K_v: 40.0}, reference: 0.0}
  - {name: bar_y, kind: rigid_coupling, mode: (y_A + y_B)/2, unit: m, gains: {K_p: 400.0, K_v: 40.0}}
  - {name: bar_z, kind: position, mode: (z_A + z_B)/2, unit: m, gains: {K_p: 400.0, K_v: 40.0}, reference: 0.43306}
  - {name: bar_roll, kind: rigid_coupling, mode: (roll_A + roll_B)/2, unit: rad, gains: {K_p: 400.0, K_v: 40.0}}
  - {name: bar_pitch, kind: rigid_coupling, mode: (pitch_A + pitch_B)/2, unit: rad, gains: {K_p: 400.0, K_v: 40.0}}
  - {name: bar_yaw, kind: rigid_coupling, mode: (yaw_A + yaw_B)/2, unit: rad, gains: {K_p: 400.0, K_v: 40.0}}

limits:                         # a box about the working pose for each joint of each arm
  - {name: pan, kind: virtual_position, targets: [shoulder_pan_joint_A, shoulder_pan_joint_B], lower: -0.5, upper: 0.5, priority: 1, gains: {K_p: 600.0, K_v: 70.0}, tolerance: 0.03}
  - {name: lift, kind: virtual_position, targets: [shoulder_lift_joint_A, shoulder_lift_joint_B], lower: -1.9, upper: -1.2, priority: 3, gains: {K_p: 600.0, K_v: 70.0}, tolerance: 0.03}
  - {name: elbow, kind: virtual_position, targets: [elbow_joint_A, elbow_joint_B], lower: 1.0, upper: 2.0, priority: 5, gains: {K_p: 600.0, K_v: 70.0}, tolerance: 0.03}
  - {name: wrist_1, kind: virtual_position, targets: [wrist_1_joint_A, wrist_1_joint_B], lower: -1.9, upper: -1.2, priority: 7, gains: {K_p: 600.0, K_v: 70.0}, tolerance: 0.03}
  - {name: wrist_2, kind: virtual_position, targets: [wrist_2_joint_A, wrist_2_joint_B], lower: -1.9, upper: -1.2, priority: 9, gains: {K_p: 600.0, K_v: 70.0}, tolerance: 0.03}
  - {name: wrist_3, kind: virtual_position, targets: [wrist_3_joint_A, wrist_3_joint_B], lower: -0.5, upper: 0.5, priority: 11, gains: {K_p: 600.0, K_v: 70.0}, tolerance: 0.03}

roles:
  - name: approach
    functions: {span: 1, rel_x: 2, rel_z: 3, rel_roll: 4, rel_pitch: 5, rel_yaw: 6, bar_y: 7,
                bar_z: 8, bar_x: 9, bar_roll: 10, bar_pitch: 11, bar_yaw: 12}
  - name: carry
    functions: {squeeze: 1, rel_x: 2, rel_z: 3, rel_roll: 4, rel_pitch: 5, rel_yaw: 6, bar_y: 7,
                bar_z: 8, bar_x: 9, bar_roll: 10, bar_pitch: 11, bar_yaw: 12}

observers:
  disturbance: {enabled: true, cutoff: 300.0}
  reaction_force: {cutoff: 100.0, gravity: 9.81}   # removes the links' weight, from the URDF's masses
  velocity: {cutoff: 1000.0}

# both arms in ur5_reach's working pose, but with the tools tilted 0.17 rad
# (wrist_2 at -1.4, not -pi/2): with the tools exactly vertical, wrist_3's axis is
# parallel to the base joint's and the fallback's candidates tie to rounding (fTr
# entries of 1e-11), and `make test` failed 8 of 43 on answers off the table
configuration:
  nominal: {shoulder_lift_joint_A: -1.5707963267948966, elbow_joint_A: 1.5707963267948966,
            wrist_1_joint_A: -1.5707963267948966, wrist_2_joint_A: -1.4,
            shoulder_lift_joint_B: -1.5707963267948966, elbow_joint_B: 1.5707963267948966,
            wrist_1_joint_B: -1.5707963267948966, wrist_2_joint_B: -1.4}

simulation:                     # the tools close on the bar, lift it 5 cm, then move it 5 cm along x
  duration: 4.5
  substeps: 5
  initial: {shoulder_lift_joint_A: -1.5707963267948966, elbow_joint_A: 1.5707963267948966,
            wrist_1_joint_A: -1.5707963267948966, wrist_2_joint_A: -1.4,
            shoulder_lift_joint_B: -1.5707963267948966, elbow_joint_B: 1.5707963267948966,
            wrist_1_joint_B: -1.5707963267948966, wrist_2_joint_B: -1.4}
  roles:
    - {at: 0.0, role: approach}   # the tools close to 2 mm from the bar's ends
    - {at: 1.0, role: carry}      # they squeeze it, the support goes, the bar is lifted and moved
  plant:
    motor_defaults: {inertia_factor: 1.1, viscous: 0.5, coulomb: 0.2}
    gravity: 9.81
    free_bodies:                  # a 1 kg bar, 30 cm long between the tools
      - {name: bar, mass: 1.0, initial: [0.0, 0.0, 0.43306], inertia: [0.0078, 0.0006, 0.0078],
         shape: {type: box, size: [0.03, 0.15, 0.03]}}   # for the MuJoCo plant
    contacts:                     # the tools' faces against the bar's ends
      - {point: tool_A, body: bar, normal: [0, 1, 0], radius: 0.15, stiffness: 2000.0, damping: 20.0}
      - {point: tool_B, body: bar, normal: [0, -1, 0], radius: 0.15, stiffness: 2000.0, damping: 20.0}
    body_forces:                  # a support holds the bar until 1.3 s
      - body: bar
        force: [0, 0, "9.81*(1 - min(max((t - 1.3)/0.3, 0), 1))"]
  references:
    span: 0.32 - 0.016*min(max(t - 0.2, 0), 0.5)/0.5
    bar_z: 0.43306 + 0.05*min(max(t - 1.8, 0), 1.0)
    bar_x: 0.05*min(max(t - 2.9, 0), 1.0)
  checks:
    - {kind: force, function: squeeze, start: 1.5, tolerance: 5.0}
    - {kind: position, function: bar_z, start: 3.0, tolerance: 0.003}
    - {kind: position, function: bar_x, start: 4.1, tolerance: 0.003}
