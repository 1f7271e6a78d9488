# yaml-language-server: $schema=../../../schema/fmcc-spec.schema.json
# panda_reach.yaml with a null-space coordinate for the redundancy: the
# elbow's swivel angle about the shoulder-wrist line (docs/robots.md, "A
# swivel angle"), written over the chain links' origins the URDF block names
# (panda_link2_x ...: S the shoulder, E the elbow at link 4, W the wrist at
# link 7, which the hand's pose fixes). With u = W - S, e = E - S, the angle
# of e about u from the vertical plane through u:
#   psi = atan2(e . (u x z) / |u|, e_z - u_z (e . u) / |u|^2).
# The hand moves 5 cm along x and back while its pose and the swivel are held.
fmcc: 1
name: panda_swivel
description: A URDF-described Panda holds its hand's pose and its elbow's swivel angle and moves the hand along x.
sample_time: 1.0e-3             # s (1 kHz, the Panda's control rate)

arm_types:
  - name: panda
    urdf:
      file: package://example-robot-data/robots/panda_description/urdf/panda.urdf
      base: panda_link0
      tip: panda_hand
      placement: {xyz: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
      # the hand pointing down (R = Rx(pi)) is where the Euler angles are 0,
      # far from their singularity at pitch = ±pi/2 (docs/robots.md)
      orientation_reference: [pi, 0.0, 0.0]
      # reflected rotor inertia and torque constant: illustrative values
      # (URDF carries neither); each joint's current limit is its URDF
      # effort / 5 N m/A (87 N m → 17.4 A, 12 N m → 2.4 A)
      motor: {inertia: 0.5, torque_constant: 5.0}
      # the URDF's position limits are limits by default; this spec's
      # limits: below replace those of joints 2-6 by a box about the ready
      # pose free of the singular set; joint 7 keeps its full URDF range, and
      # joint 1 is left out: with the hand's pose held it cannot reach its
      # URDF bound (docs/robots.md, "Limits from the URDF")
      limits: {exclude: [panda_joint1_position], tolerance: 0.03,
               gains: {position: {K_p: 600.0, K_v: 70.0}}}
    coordinates:
      x: tip_x
      y: tip_y
      z: tip_z
      roll: tip_roll
      pitch: tip_pitch
      yaw: tip_yaw
      # the redundancy: the elbow's swivel angle (rad), the self-motion itself
      swivel: "atan2(((panda_link4_x - panda_link2_x)*(panda_link7_y - panda_link2_y) - (panda_link4_y - panda_link2_y)*(panda_link7_x - panda_link2_x))/sqrt(((panda_link7_x - panda_link2_x)^2 + (panda_link7_y - panda_link2_y)^2 + (panda_link7_z - panda_link2_z)^2)), (panda_link4_z - panda_link2_z) - (panda_link7_z - panda_link2_z)*((panda_link4_x - panda_link2_x)*(panda_link7_x - panda_link2_x) + (panda_link4_y - panda_link2_y)*(panda_link7_y - panda_link2_y) + (panda_link4_z - panda_link2_z)*(panda_link7_z - panda_link2_z))/((panda_link7_x - panda_link2_x)^2 + (panda_link7_y - panda_link2_y)^2 + (panda_link7_z - panda_link2_z)^2))"

arms:
  - {name: A, type: panda}

functions:
  - {name: hand_x, kind: position, mode: x_A, unit: m, gains: {K_p: 400.0, K_v: 40.0}, reference: 0.3069}
  - {name: hand_y, kind: position, mode: y_A, unit: m, gains: {K_p: 400.0, K_v: 40.0}, reference: 0.0}
  - {name: hand_z, kind: position, mode: z_A, unit: m, gains: {K_p: 400.0, K_v: 40.0}, reference: 0.5903}
  - {name: hand_roll, kind: position, mode: roll_A, unit: rad, gains: {K_p: 400.0, K_v: 40.0}}
  - {name: hand_pitch, kind: position, mode: pitch_A, unit: rad, gains: {K_p: 400.0, K_v: 40.0}}
  - {name: hand_yaw, kind: position, mode: yaw_A, unit: rad, gains: {K_p: 400.0, K_v: 40.0}}
  - {name: swivel, kind: position, mode: swivel_A, unit: rad, gains: {K_p: 400.0, K_v: 40.0}}

limits:                         # replace the URDF's ranges of joints 2-6; joints 3 and 5 get
                                # +-1.5 rad, where joint 3 as the redundancy falls to
                                # sigma_min 0.00085 over the box and the swivel keeps 0.063
  - {name: shoulder, kind: virtual_position, target: panda_joint2_A, lower: -1.1, upper: -0.5, priority: 1, gains: {K_p: 600.0, K_v: 70.0}, tolerance: 0.03}
  - {name: elbow_bend, kind: virtual_position, target: panda_joint4_A, lower: -2.7, upper: -2.0, priority: 2, gains: {K_p: 600.0, K_v: 70.0}, tolerance: 0.03}
  - {name: upper_arm_roll, kind: virtual_position, target: panda_joint3_A, lower: -1.5, upper: 1.5, priority: 4, gains: {K_p: 600.0, K_v: 70.0}, tolerance: 0.03}
  - {name: wrist_roll, kind: virtual_position, target: panda_joint5_A, lower: -1.5, upper: 1.5, priority: 5, gains: {K_p: 600.0, K_v: 70.0}, tolerance: 0.03}
  - {name: wrist_bend, kind: virtual_position, target: panda_joint6_A, lower: 1.2, upper: 1.9, priority: 3, gains: {K_p: 600.0, K_v: 70.0}, tolerance: 0.03}

roles:
  - name: reach
    functions: {hand_x: 1, hand_y: 2, hand_z: 3, hand_roll: 4, hand_pitch: 5, hand_yaw: 6, swivel: 7}

observers:                      # cutoffs in rad/s
  disturbance: {enabled: true, cutoff: 300.0}
  reaction_force: {cutoff: 100.0}
  velocity: {cutoff: 1000.0}

configuration:                  # the Panda's "ready" pose
  nominal: {panda_joint1_A: 0.0, panda_joint2_A: -0.7853981633974483, panda_joint3_A: 0.0,
            panda_joint4_A: -2.356194490192345, panda_joint5_A: 0.0,
            panda_joint6_A: 1.5707963267948966, panda_joint7_A: 0.7853981633974483}

simulation:
  duration: 2.0
  substeps: 5
  initial: {panda_joint1_A: 0.0, panda_joint2_A: -0.7853981633974483, panda_joint3_A: 0.0,
            panda_joint4_A: -2.356194490192345, panda_joint5_A: 0.0,
            panda_joint6_A: 1.5707963267948966, panda_joint7_A: 0.7853981633974483}
  plant:
    motor_defaults: {inertia_factor: 1.2, viscous: 0.5, coulomb: 0.2}
  references:                   # out 5 cm along x and back
    hand_x: 0.3069 + 0.05*min(max(t - 0.2, 0), 0.5)/0.5 - 0.05*min(max(t - 1.1, 0), 0.5)/0.5
  checks:
    - {kind: position, function: hand_x, start: 1.8, tolerance: 0.002}
    - {kind: position, function: hand_z, start: 0.1, tolerance: 0.002}
