# yaml-language-server: $schema=../schema/fmcc-spec.schema.json
# Fig. 1 of Tsuji, Ohnishi, Šabanović (IEEE TIE 2007): robots A and B in 1-D
# grasp a load and carry it. The grasping function (force control) works on
# the mode x_A - x_B, the moving function (position control) on (x_A + x_B)/2.
# When robot B reaches its position limit (Fig. 1(c)) the limit function takes
# the moving function's place and the grasp is sustained.
fmcc: 1
name: two_robot_1d
description: Two 1-D robots grasp a load and move it; robot B has a position limit.
sample_time: 1.0e-4            # s (10 kHz)

motors:                         # linear motors: inertia in kg, K_tn in N/A
  - {name: A, inertia: 0.5, torque_constant: 2.0, current_limit: 25.0}
  - {name: B, inertia: 0.5, torque_constant: 2.0, current_limit: 25.0}

arms:                           # in 1-D, aTv = I: each robot's position is its motor's
  - name: robot_A
    coordinates: {x_A: A}
    chain: {joints: [{name: slide, type: prismatic, axis: [1, 0, 0], angle: A}]}   # for MuJoCo
  - name: robot_B
    coordinates: {x_B: B}
    chain: {joints: [{name: slide, type: prismatic, axis: [1, 0, 0], angle: B}]}

functions:
  - name: grasp
    kind: grasping
    mode: x_A - x_B             # A is left of the load, B right of it: squeezing raises this mode
    gains: {K_f: 4.0, K_v: 120.0}  # K_v 70 leaves 25 deg of phase margin against the load's spring (docs/stability.md)
    reference: 20.0             # N along the mode (10 N on each side of the load)
  - name: move
    kind: position
    mode: (x_A + x_B) / 2       # the load's centre
    gains: {K_p: 600.0, K_v: 70.0}
    reference: 0.06

limits:
  - name: B_position
    kind: arm_position
    target: x_B
    lower: -0.5
    upper: 0.25
    priority: 1
    gains: {K_p: 600.0, K_v: 70.0}
    tolerance: 0.005            # m past the bound the harness accepts

roles:
  - name: carry
    functions: {grasp: 1, move: 2}

observers:                      # cutoffs in rad/s
  disturbance: {enabled: true, cutoff: 500.0}
  reaction_force: {cutoff: 200.0}
  velocity: {cutoff: 2000.0}

configuration:
  nominal: {A: 0.0, B: 0.1}

simulation:
  duration: 3.5
  substeps: 10
  initial: {A: 0.0, B: 0.12}   # the load (0.1 m wide) sits loose between A and B
  plant:
    motors:                     # the true plant: inertia off nominal, friction
      A: {inertia: 0.6, viscous: 2.0, coulomb: 0.5}
      B: {inertia: 0.4, viscous: 3.0, coulomb: 0.8}
    springs:
      - {name: load, mode: x_B - x_A, rest: 0.1, stiffness: 2000.0, damping: 5.0}
      - {name: load, mode: x_B - x_A, rest: 0.1, stiffness: 2000.0, damping: 5.0}
  references:                   # the load is carried right, past B's limit, then back
    move: 0.06 + 0.2*min(max(t - 0.5, 0), 1) - 0.2*min(max(t - 2.2, 0), 1)
  checks:
    # judged on the estimate and on the plant's true force (issue 28): carrying at
    # 0.2 m/s with the true inertias 20 % off nominal, the true grip is 2.3 N off
    # at worst while the estimate is within 1.2 N
    - {kind: force, function: grasp, start: 0.4, tolerance: 3.0}
  engaged_limits: [B_position]

uncertainty:                    # fmcc verify's samples (docs/verify.md)
  motor_inertia: {uniform: [0.8, 1.2]}        # factor on each motor's nominal inertia J_n
  viscous: {uniform: [0.5, 1.5]}
  coulomb: {uniform: [0.5, 1.5]}
  contact_stiffness: {log_uniform: [0.5, 2.0]}   # the load's stiffness
  position_noise: {uniform: [0.0, 2.0e-6]}      # m, the encoders' noise
  current_noise: {uniform: [0.0, 0.05]}          # A
  delay: {choice: [0, 1]}                        # samples
  jitter: {uniform: [0.0, 0.1]}
