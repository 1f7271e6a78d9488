# A position limit that engages and then releases (issue 15): two_robot_1d's
# robots carry the load left until robot A reaches its virtual motor's lower
# bound, the limit takes the moving function's place, and the reference comes
# back to 0. Robot A's hold approaches its bound from outside and parks a hair
# outside it, so a release that asks for the value to be inside never comes;
# the moving function must track again once its reference is back inside.
# At 3.2 s a push on robot A (another motion disturbing the joint).
fmcc: 1
name: pull_back
description: Two 1-D robots carry a load into robot A's position limit and back.
sample_time: 1.0e-4            # s (10 kHz)

motors:                         # linear motors: inertia in kg, K_tn in N/A
  - {name: A, inertia: 0.5, torque_constant: 2.0, current_limit: 15.0}
  - {name: B, inertia: 0.5, torque_constant: 2.0, current_limit: 15.0}

arms:                           # in 1-D, aTv = I: each robot's position is its motor's
  - name: robot_A
    coordinates: {x_A: A}
  - name: robot_B
    coordinates: {x_B: B}

functions:
  - name: grasp
    kind: grasping
    mode: x_A - x_B             # A is left of the load, B right of it: squeezing raises this mode
    gains: {K_f: 4.0, K_v: 120.0}  # two_robot_1d's (issue 29: K_v 70 is short of phase margin)
    reference: 20.0             # N along the mode (10 N on each side of the load)
  - name: move_x
    kind: position
    mode: (x_A + x_B) / 2       # the load's centre
    gains: {K_p: 600.0, K_v: 70.0}
    reference: 0.06

limits:
  - name: A_position
    kind: virtual_position
    target: A
    lower: -0.15
    upper: 0.5
    priority: 1
    gains: {K_p: 600.0, K_v: 150.0}  # overdamped: the hold creeps to its bound from outside
    tolerance: 0.005            # m past the bound the harness accepts

roles:
  - name: carry
    functions: {grasp: 1, move_x: 2}

observers:                      # cutoffs in rad/s
  disturbance: {enabled: true, cutoff: 500.0}
  reaction_force: {cutoff: 200.0}
  velocity: {cutoff: 2000.0}

configuration:
  nominal: {A: 0.0, B: 0.1}

simulation:
  duration: 4.0
  substeps: 10
  initial: {A: 0.0, B: 0.12}   # the load (0.1 m wide) sits loose between A and B
  plant:
    motors:                     # the true plant: inertia off nominal, friction
      A: {inertia: 0.6, viscous: 2.0, coulomb: 0.5}
      B: {inertia: 0.4, viscous: 3.0, coulomb: 0.8}
    springs:
      - {name: load, mode: x_B - x_A, rest: 0.1, stiffness: 2000.0, damping: 5.0}
    external_forces:            # a 4 N push on robot A, to the right, from 3.2 s
      - {coordinate: x_A, force: "4*min(max(t - 3.2, 0)/0.05, 1)"}
  references:                   # carried left past A's bound (centre -0.1), held, back to 0
    move_x: 0.06 - 0.26*min(max(t - 0.5, 0)/1.3, 1) + 0.2*min(max(t - 2.0, 0)/0.5, 1)
  checks:
    - {kind: force, function: grasp, start: 0.4, tolerance: 3.0}   # the stop at the bound jolts it
    - {kind: position, function: move_x, start: 2.8, tolerance: 0.005}
  engaged_limits: [A_position]
