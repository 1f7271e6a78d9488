# yaml-language-server: $schema=../../../schema/fmcc-spec.schema.json
# Issue 29, "the whole workspace the task uses": a planar two-link arm
# presses its tip down on a table (a one-sided spring on y) and slides it
# out along x. The press's mode is y, and the inertia the loop acts on,
# (row J⁻¹ rowᵀ)⁻¹ with row = ∂y/∂q, grows as the elbow opens: its force
# loop meets the margins at the nominal pose and not at the slide's far
# end, which only the per-mode analysis along the scenario's path sees
# (tests/function_modes/test_path_modes.py).
fmcc: 1
name: press_reach
description: A planar arm presses on a table and slides its tip outwards.
sample_time: 1.0e-3

motors:
  - {name: q1, inertia: 0.05, torque_constant: 1.0, current_limit: 100.0}
  - {name: q2, inertia: 0.05, torque_constant: 1.0, current_limit: 100.0}

arms:
  - name: arm
    coordinates:
      x: 0.3*cos(q1) + 0.3*cos(q1 + q2)
      y: 0.3*sin(q1) + 0.3*sin(q1 + q2)

functions:
  - {name: press, kind: force, mode: y, unit: m, gains: {K_f: 0.75, K_v: 40.0}, reference: -10.0}
  - {name: slide, kind: position, mode: x, unit: m, gains: {K_p: 900.0, K_v: 60.0}, reference: 0.19}

roles:
  - name: press
    functions: {press: 1, slide: 2}

observers:
  disturbance: {enabled: true, cutoff: 300.0}
  reaction_force: {cutoff: 100.0}
  velocity: {cutoff: 1000.0}

configuration:
  nominal: {q1: 0.3, q2: 1.6}

simulation:
  duration: 3.0
  initial: {q1: 0.3, q2: 1.6}
  plant:
    springs:
      - {name: table, mode: y, rest: 0.372, stiffness: 5000.0, damping: 20.0}
  references:
    press: -10.0*min(max(t - 0.1, 0), 0.3)/0.3
    slide: 0.19 + 0.25*min(max(t - 1.0, 0), 1.0)
  checks:
    - {kind: force, function: press, start: 0.6, tolerance: 2.0}
