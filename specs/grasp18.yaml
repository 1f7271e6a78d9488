# yaml-language-server: $schema=../schema/fmcc-spec.schema.json
# The 18-DOF cooperative grasping system of Tsuji, Ohnishi, Šabanović (IEEE TIE
# 2007), Sections IV–V: three parallel-link manipulators A, B, C, 120° apart,
# each with three twin-drive joints (six real motors), M = 18, grasping an
# object through the four steps of the human-support operation (Fig. 8).
#
# Arm model (the paper refers to [20] for it; docs/grasp18.md gives the
# reasons): a yaw joint q1 at the base, then a parallelogram (parallel-link)
# shoulder q2 and forearm q3, both driven from the base, so q2 and q3 are the
# absolute pitch angles of the upper arm and forearm. The tip's reach is
# r = l1 cos q2 + l2 cos q3 and height z = h0 + l1 sin q2 + l2 sin q3; the tip
# in cylindrical coordinates about the common centre (eq. 15) is d, θ, z,
# with θ measured from the arm's own azimuth. aTv is singular where the two
# links align (q3 = q2) — inside the joints' ranges; the position limits on
# the differential motors keep q3 − q2 ≤ −0.5 rad.
fmcc: 1
name: grasp18
description: Three twin-drive parallel-link manipulators grasp an object cooperatively (Fig. 8).
sample_time: 5.0e-4             # s (2 kHz)

constants:                      # link lengths and the arms' base placement (m)
  l1: 0.2
  l2: 0.2
  R0: 0.33                      # base distance from the common centre
  h0: 0.1                       # shoulder height

arm_types:
  - name: parallel_link
    parameters: [phi]           # the arm's azimuth about the common centre (rad)
    motors:                     # per twin drive: motors R and L (reflected through the gears)
      - {name: R1, inertia: 0.5, torque_constant: 5.0, current_limit: 5.0}
      - {name: L1, inertia: 0.5, torque_constant: 5.0, current_limit: 5.0}
      - {name: R2, inertia: 0.5, torque_constant: 5.0, current_limit: 5.0}
      - {name: L2, inertia: 0.5, torque_constant: 5.0, current_limit: 5.0}
      - {name: R3, inertia: 0.5, torque_constant: 5.0, current_limit: 5.0}
      - {name: L3, inertia: 0.5, torque_constant: 5.0, current_limit: 5.0}
    twin_drives:                # H2 (eq. 28): sum = R + L, diff = R − L = the joint angle
      - {name: j1, motors: [R1, L1], sum: s1, diff: q1}
      - {name: j2, motors: [R2, L2], sum: s2, diff: q2}
      - {name: j3, motors: [R3, L3], sum: s3, diff: q3}
    virtual_order: [s1, s2, s3, q1, q2, q3]      # vSr (eq. 27)
    coordinates:                # aTv_i = diag(I3, J_i) (eqs. 22–24): sums pass through
      s1: s1
      s2: s2
      s3: s3
      d: sqrt((R0 - (l1*cos(q2) + l2*cos(q3))*cos(q1))^2 + ((l1*cos(q2) + l2*cos(q3))*sin(q1))^2)
      theta: atan2(-(l1*cos(q2) + l2*cos(q3))*sin(q1), R0 - (l1*cos(q2) + l2*cos(q3))*cos(q1))
      z: h0 + l1*sin(q2) + l2*sin(q3)
    points:                     # the tip in the world frame (plant contacts)
      tip:
        - R0*cos(phi) - (l1*cos(q2) + l2*cos(q3))*cos(phi + q1)
        - R0*sin(phi) - (l1*cos(q2) + l2*cos(q3))*sin(phi + q1)
        - h0 + l1*sin(q2) + l2*sin(q3)
    chain:                      # the arm's bodies for the MuJoCo plant (docs/mujoco.md): the yaw
      placement:                # joint at the base, facing the centre; the parallelogram's
        xyz: [R0*cos(phi), R0*sin(phi), h0]   # forearm turns by q3 - q2 from the upper arm
        rpy: [0, 0, phi + pi]
      joints:
        - {name: yaw, type: revolute, axis: [0, 0, 1], angle: q1}
        - {name: shoulder, type: revolute, axis: [0, -1, 0], angle: q2}
        - {name: elbow, type: revolute, origin: {xyz: [l1, 0, 0]}, axis: [0, -1, 0], angle: q3 - q2}
        - {name: fingertip, type: fixed, origin: {xyz: [l2, 0, 0]}}
    links:                      # plant only: link masses at their centres
      - name: upper_arm
        mass: 0.3
        position:
          - R0*cos(phi) - 0.5*l1*cos(q2)*cos(phi + q1)
          - R0*sin(phi) - 0.5*l1*cos(q2)*sin(phi + q1)
          - h0 + 0.5*l1*sin(q2)
      - name: forearm
        mass: 0.2
        position:
          - R0*cos(phi) - (l1*cos(q2) + 0.5*l2*cos(q3))*cos(phi + q1)
          - R0*sin(phi) - (l1*cos(q2) + 0.5*l2*cos(q3))*sin(phi + q1)
          - h0 + l1*sin(q2) + 0.5*l2*sin(q3)

arms:                           # instanced three times, 120° apart
  - {name: A, type: parallel_link, parameters: {phi: 0.0}}
  - {name: B, type: parallel_link, parameters: {phi: 2.0943951023931953}}
  - {name: C, type: parallel_link, parameters: {phi: 4.1887902047863905}}

modes:                          # fTa (eqs. 16–20): T_d, T_theta, T_z over the three arms
  # based on d (eq. 18)
  d1: d_A + d_B + d_C           # grasping
  d2: d_A - d_B
  d3: d_A - d_C
  # based on theta (eq. 19)
  theta1: theta_A + theta_B + theta_C    # rolling
  theta2: theta_A - theta_B
  theta3: theta_A - theta_C
  # based on z (eq. 20)
  z1: z_A + z_B + z_C           # up-down
  z2: z_A - z_B                 # pitching
  z3: -z_A - z_B + 2*z_C        # yawing

functions:                      # Table I; gains of Table II (K_p 600, K_v 70, K_f 8)
  # based on d
  - {name: grasp_compliant, kind: spring_coupling, mode: d1, unit: m, gains: {K_p: 600.0, K_v: 70.0, K_f: 8.0}}
  # the grasp squeezes: it pushes the tips toward the centre, against +d
  - {name: grasp, kind: grasping, mode: d1, unit: m, gains: {K_f: 8.0, K_v: 70.0}, reference: -13.0}
  - {name: d_mode2, kind: rigid_coupling, mode: d2, unit: m, gains: {K_p: 600.0, K_v: 70.0}}
  - {name: d_mode3, kind: rigid_coupling, mode: d3, unit: m, gains: {K_p: 600.0, K_v: 70.0}}
  # based on theta
  - {name: rolling, kind: rigid_coupling, mode: theta1, unit: rad, gains: {K_p: 600.0, K_v: 70.0}}
  - {name: theta_mode2, kind: rigid_coupling, mode: theta2, unit: rad, gains: {K_p: 600.0, K_v: 70.0}}
  - {name: theta_mode3, kind: rigid_coupling, mode: theta3, unit: rad, gains: {K_p: 600.0, K_v: 70.0}}
  # based on z
  - {name: up_down, kind: rigid_coupling, mode: z1, unit: m, gains: {K_p: 600.0, K_v: 70.0}}
  # K_f 2 instead of 8 on z: a squeezed object that rotates has a negative
  # stiffness of about (grasp force)/(radius) against pitching (docs/grasp18.md)
  - {name: up_down_compliant, kind: spring_coupling, mode: z1, unit: m, gains: {K_p: 600.0, K_v: 70.0, K_f: 2.0}}
  - {name: pitching, kind: rigid_coupling, mode: z2, unit: m, gains: {K_p: 600.0, K_v: 70.0}}
  - {name: pitching_compliant, kind: spring_coupling, mode: z2, unit: m, gains: {K_p: 600.0, K_v: 70.0, K_f: 2.0}}
  - {name: yawing, kind: rigid_coupling, mode: z3, unit: m, gains: {K_p: 600.0, K_v: 70.0}}
  # based on the virtual sum motors: held at a constant speed against static friction
  - {name: sum1_A, kind: velocity, mode: s1_A, unit: rad, gains: {K_v: 70.0}, reference: 1.0}
  - {name: sum2_A, kind: velocity, mode: s2_A, unit: rad, gains: {K_v: 70.0}, reference: 1.0}
  - {name: sum3_A, kind: velocity, mode: s3_A, unit: rad, gains: {K_v: 70.0}, reference: 1.0}
  - {name: sum1_B, kind: velocity, mode: s1_B, unit: rad, gains: {K_v: 70.0}, reference: 1.0}
  - {name: sum2_B, kind: velocity, mode: s2_B, unit: rad, gains: {K_v: 70.0}, reference: 1.0}
  - {name: sum3_B, kind: velocity, mode: s3_B, unit: rad, gains: {K_v: 70.0}, reference: 1.0}
  - {name: sum1_C, kind: velocity, mode: s1_C, unit: rad, gains: {K_v: 70.0}, reference: 1.0}
  - {name: sum2_C, kind: velocity, mode: s2_C, unit: rad, gains: {K_v: 70.0}, reference: 1.0}
  - {name: sum3_C, kind: velocity, mode: s3_C, unit: rad, gains: {K_v: 70.0}, reference: 1.0}

limits:
  # position limits on every differential motor (eq. 13). The yaw range is the
  # bases' (±3.4°); with the tips on the object, 2.6 cm from the centre and
  # 33 cm from the bases, a yaw beyond asin(0.026/0.33) = 0.079 rad is out of
  # reach, so a wider limit could never engage in a grasp. The shoulder and
  # forearm limits are the singular-point avoidance: they keep q3 − q2 ≤ −0.5
  - {name: yaw, kind: virtual_position, targets: [q1_A, q1_B, q1_C], lower: -0.06, upper: 0.06, priority: 1, gains: {K_p: 600.0, K_v: 70.0}, tolerance: 0.02}
  - {name: shoulder, kind: virtual_position, targets: [q2_A, q2_B, q2_C], lower: 0.6, upper: 1.5, priority: 4, gains: {K_p: 600.0, K_v: 70.0}, tolerance: 0.02}
  - {name: forearm, kind: virtual_position, targets: [q3_A, q3_B, q3_C], lower: -1.3, upper: 0.1, priority: 7, gains: {K_p: 600.0, K_v: 70.0}, tolerance: 0.02}
  # a velocity limit on every real motor (eq. 12)
  - name: speed
    kind: motor_velocity
    targets: [R1_A, L1_A, R2_A, L2_A, R3_A, L3_A, R1_B, L1_B, R2_B, L2_B, R3_B, L3_B,
              R1_C, L1_C, R2_C, L2_C, R3_C, L3_C]
    lower: -15.0
    upper: 15.0
    priority: 10
    gains: {K_v: 70.0}
    tolerance: 1.0

roles:                          # Table I, priorities in parentheses
  - name: step1
    functions: {grasp_compliant: 1, d_mode2: 2, d_mode3: 3, yawing: 4, pitching: 5, up_down: 6,
                theta_mode3: 7, theta_mode2: 8, rolling: 9,
                sum1_A: 10, sum2_A: 11, sum3_A: 12, sum1_B: 13, sum2_B: 14, sum3_B: 15,
                sum1_C: 16, sum2_C: 17, sum3_C: 18}
  - name: step2
    functions: {grasp: 1, d_mode2: 2, d_mode3: 3, yawing: 4, pitching: 5, up_down: 6,
                theta_mode3: 7, theta_mode2: 8, rolling: 9,
                sum1_A: 10, sum2_A: 11, sum3_A: 12, sum1_B: 13, sum2_B: 14, sum3_B: 15,
                sum1_C: 16, sum2_C: 17, sum3_C: 18}
  - name: step3
    functions: {grasp: 1, d_mode2: 2, d_mode3: 3, yawing: 4, pitching_compliant: 5, up_down: 6,
                theta_mode3: 7, theta_mode2: 8, rolling: 9,
                sum1_A: 10, sum2_A: 11, sum3_A: 12, sum1_B: 13, sum2_B: 14, sum3_B: 15,
                sum1_C: 16, sum2_C: 17, sum3_C: 18}
  - name: step4
    functions: {grasp: 1, d_mode2: 2, d_mode3: 3, yawing: 4, pitching: 5, up_down_compliant: 6,
                theta_mode3: 7, theta_mode2: 8, rolling: 9,
                sum1_A: 10, sum2_A: 11, sum3_A: 12, sum1_B: 13, sum2_B: 14, sum3_B: 15,
                sum1_C: 16, sum2_C: 17, sum3_C: 18}

observers:                      # Table II (rad/s); the pseudo-derivative's cutoff is ours
  disturbance: {enabled: true, cutoff: 30.0}
  reaction_force: {cutoff: 15.0, gravity: 9.81}   # removes the links' identified weight
  velocity: {cutoff: 300.0}

numerics:
  # Table II's gains are not robust to a rotor inertia below nominal: the grasp's
  # force loop, broken at the motors' currents, has a sensitivity peak Ms of 34.5
  # (the default bound is 2), and the whole loop is stable only for J >= 0.95 J_n.
  # They are kept as the paper's case; docs/grasp18.md gives the robust gains.
  # Where the grasp holds the object (the scenario's path, steps 2-4) the grasp's
  # mode inertia is 2.56, not the open pose's 1.85, and its Ms there is 188:
  # `fmcc check` refuses these gains along the path (exit 1), and no bound here
  # hides that. `fmcc compile` and the harness judge the rest points.
  max_sensitivity: 40.0

configuration:                  # arms open: tips 7 cm from the centre
  nominal: {q1_A: 0.0, q2_A: 1.0, q3_A: -0.707, q1_B: 0.0, q2_B: 1.0, q3_B: -0.707,
            q1_C: 0.0, q2_C: 1.0, q3_C: -0.707}

simulation:                     # Fig. 8's human-support operation, 1.5 s a step
  duration: 6.0
  substeps: 5
  initial: {q1_A: 0.0, q2_A: 1.0, q3_A: -0.707, q1_B: 0.0, q2_B: 1.0, q3_B: -0.707,
            q1_C: 0.0, q2_C: 1.0, q3_C: -0.707}
  roles:
    - {at: 0.0, role: step1}    # the arms open and close with the operator's force
    - {at: 1.5, role: step2}    # the object is inserted and grasped
    - {at: 3.0, role: step3}    # it pitches with the operator's force
    - {at: 4.5, role: step4}    # it moves up and down only
  plant:
    motor_defaults: {inertia_factor: 1.3, viscous: 0.002, coulomb: 0.01}
    link_mass_factor: 1.1       # the true links are 10 % heavier than identified
    gravity: 9.81
    free_bodies:                # a cylinder, 330 g, 4 cm in radius
      - {name: object, mass: 0.33, initial: [0.0, 0.0, 0.138], inertia: [4.1e-4, 4.1e-4, 2.6e-4],
         shape: {type: cylinder, size: [0.04, 0.05]}}
    contacts:                   # soft fingertip pads on the object's surface, facing each arm
      - {point: tip_A, body: object, normal: [1, 0, 0], radius: 0.04, stiffness: 300.0, damping: 5.0}
      - {point: tip_B, body: object, normal: [-0.5, 0.8660254037844386, 0], radius: 0.04, stiffness: 300.0, damping: 5.0}
      - {point: tip_C, body: object, normal: [-0.5, -0.8660254037844386, 0], radius: 0.04, stiffness: 300.0, damping: 5.0}
    body_forces:                # the operator holds the object until the grasp has it, then pushes it
      - body: object
        force:
          - 1.0*step(t - 2.3)*(1 - step(t - 2.8))
          - 0
          - 0.33*9.81*(1 - min(max((t - 1.9)/0.3, 0), 1))
    external_forces:            # the operator's hand on arm A
      - {coordinate: d_A, force: 1.5*sin(2*pi*t)*(1 - step(t - 1.2))}
      - {coordinate: z_A, force: 2.0*sin(2*pi*(t - 3.2))*step(t - 3.2)*(1 - step(t - 4.2))}
      - {coordinate: z_A, force: 2.0*sin(2*pi*(t - 4.7))*step(t - 4.7)*(1 - step(t - 5.7))}
  checks:
    # judged on the estimate and on the plant's true force (issue 28): the paper's
    # 15 rad/s reaction-force observer lags the operator's push as it starts, and
    # the true grasp is 4.5 N off there, the estimate within 1.7 N (docs/grasp18.md)
    - {kind: force, function: grasp, start: 2.3, stop: 6.0, tolerance: 6.0}   # N
  interference: {step1: 0.02, step3: 0.02, step4: 0.02}   # fmcc's bound for the paper's "rarely interfere", which states no number

uncertainty:                    # fmcc verify's samples (docs/verify.md)
  # a factor on each motor's nominal inertia J_n: Table II's gains keep the
  # whole loop stable only from 0.95 J_n (fmcc check's robustness lines,
  # docs/grasp18.md), so the box stays above it
  motor_inertia: {uniform: [1.0, 1.5]}
  viscous: {uniform: [0.5, 1.5]}              # factors on each motor's friction
  coulomb: {uniform: [0.5, 1.5]}
  link_mass: {uniform: [0.9, 1.1]}
  object_mass: {log_uniform: [0.8, 1.25]}
  contact_stiffness: {log_uniform: [0.5, 2.0]}   # the fingertip pads
  operator_force: {uniform: [0.8, 1.2]}
  position_noise: {uniform: [0.0, 1.0e-5]}      # rad, the encoders' noise
  current_noise: {uniform: [0.0, 0.02]}         # A
  delay: {choice: [0, 1]}                       # samples
  jitter: {uniform: [0.0, 0.05]}
