# yaml-language-server: $schema=../../../schema/fmcc-spec.schema.json
# Issue 29, "the RFOB as the standard form": a vertical slider presses 10 N
# on a table (a one-sided spring under it) through a motor with friction
# that is identified (motors[].friction = the plant's viscous and Coulomb).
# The reaction-force observer removes that friction inside its low-pass
# filter, so that at rest, where sign(dq) of the encoder's noise toggles
# +-Coulomb every few samples, the toggles reach the force loop filtered
# (tests/function_modes/test_rfob_friction.py runs it under noise).
fmcc: 1
name: press_friction
description: A slider with identified Coulomb friction presses on a table.
sample_time: 1.0e-3

arm_types:
  - name: slider
    motors:
      - {name: Z, inertia: 1.0, torque_constant: 1.0, current_limit: 200.0,
         friction: {viscous: 5.0, coulomb: 2.0, coulomb_speed: 1.0e-3}}
    coordinates: {z: Z}
    links: [{name: carriage, mass: 1.0, position: [0, 0, Z]}]
    chain: {joints: [{name: slide, type: prismatic, axis: [0, 0, 1], angle: Z}]}

arms:
  - {name: A, type: slider}

functions:
  - {name: press, kind: force, mode: z_A, unit: m, gains: {K_f: 0.3, K_v: 30.0}, reference: -10.0}

roles:
  - name: press
    functions: {press: 1}

observers:
  disturbance: {enabled: true, cutoff: 300.0}
  reaction_force: {cutoff: 100.0, gravity: 9.81}   # the carriage's identified weight
  velocity: {cutoff: 1000.0}

simulation:
  duration: 2.0
  substeps: 5
  initial: {Z_A: 0.0005}         # 0.5 mm above the table
  plant:
    gravity: 9.81
    motors:
      Z_A: {inertia: 1.0, viscous: 5.0, coulomb: 2.0}   # the true friction, as identified
    springs:
      - {name: table, mode: z_A, rest: 0.0, stiffness: 5000.0, damping: 50.0}
  references:                    # 10 N down, ramped in over 0.3 s
    press: -10.0*min(max(t - 0.2, 0), 0.3)/0.3
  checks:
    - {kind: force, function: press, start: 0.8, tolerance: 2.0}
