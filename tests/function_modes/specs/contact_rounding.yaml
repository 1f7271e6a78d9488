# A regression spec of issue 27's random specs (tests/generated_c/
# test_random_specs.py), found refused where it should pass: a planar arm
# holds x against a wall on x while a force function pushes along x + y.
# With x held, the wall exerts nothing on x + y (fTr⁻ᵀ X fTr⁻¹ is exactly
# 0 there), but the projection leaves rounding (2.9e-13), and fmcc check
# analyses the force loop "in contact" with that stiffness, where its free
# position is not excused: "unstable in contact (|z| = 1)", exit 1.
fmcc: 1
name: contact_rounding
sample_time: 1.0e-3
motors:
  - {name: q1, inertia: 0.05, torque_constant: 0.5, current_limit: 20.0}
  - {name: q2, inertia: 0.05, torque_constant: 0.5, current_limit: 20.0}
arms:
  - name: arm
    coordinates:
      x: 0.3*cos(q1) + 0.25*cos(q1 + q2)
      y: 0.3*sin(q1) + 0.25*sin(q1 + q2)
functions:
  - {name: hold_x, kind: position, mode: x, gains: {K_p: 400.0, K_v: 40.0}, reference: 0.2311}
  - {name: push, kind: force, mode: x + y, gains: {K_f: 0.05, K_v: 40.0}}
roles:
  - name: press
    functions: {hold_x: 1, push: 2}
observers:
  disturbance: {enabled: true, cutoff: 300.0}
  reaction_force: {cutoff: 100.0}
  velocity: {cutoff: 1000.0}
configuration:
  nominal: {q1: 0.5, q2: 1.2}
simulation:
  duration: 0.3
  initial: {q1: 0.5, q2: 1.2}
  plant:
    springs:
      - {name: wall, mode: x, rest: 0.24, stiffness: 400.0, damping: 1.0}
