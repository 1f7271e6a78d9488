# Two robots in the plane grasp a load (x), keep it level (tilt, y) and move it
# in x and y; robot B's x has a position limit that halts move_x, and check
# lists the three functions kept (issue 15: the text once named only the first).
fmcc: 1
name: planar_two
sample_time: 1.0e-4
motors:
  - {name: Ax, inertia: 0.5, torque_constant: 2.0, current_limit: 25.0}
  - {name: Ay, inertia: 0.5, torque_constant: 2.0, current_limit: 25.0}
  - {name: Bx, inertia: 0.5, torque_constant: 2.0, current_limit: 25.0}
  - {name: By, inertia: 0.5, torque_constant: 2.0, current_limit: 25.0}
arms:
  - name: robot_A
    coordinates: {x_A: Ax, y_A: Ay}
  - name: robot_B
    coordinates: {x_B: Bx, y_B: By}
functions:
  - name: grasp
    kind: grasping
    mode: x_A - x_B
    gains: {K_f: 4.0, K_v: 70.0}
    reference: 20.0
  - name: tilt
    kind: position
    mode: y_A - y_B
    gains: {K_p: 600.0, K_v: 70.0}
    reference: 0.0
  - name: move_x
    kind: position
    mode: (x_A + x_B) / 2
    gains: {K_p: 600.0, K_v: 70.0}
    reference: 0.06
  - name: move_y
    kind: position
    mode: (y_A + y_B) / 2
    gains: {K_p: 600.0, K_v: 70.0}
    reference: 0.0
limits:
  - name: B_position
    kind: arm_position
    target: x_B
    lower: -0.5
    upper: 0.25
    priority: 1
    gains: {K_p: 600.0, K_v: 70.0}
    tolerance: 0.005
roles:
  - name: carry
    functions: {grasp: 1, tilt: 2, move_x: 3, move_y: 4}
observers:
  disturbance: {enabled: true, cutoff: 500.0}
  reaction_force: {cutoff: 200.0}
  velocity: {cutoff: 2000.0}
configuration:
  nominal: {Ax: 0.0, Ay: 0.0, Bx: 0.1, By: 0.0}
