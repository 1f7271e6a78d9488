# yaml-language-server: $schema=../../../schema/fmcc-spec.schema.json
# Issue 28, "checks judged on the truth": a vertical slider presses on a
# table (a one-sided spring under it). Its reaction-force observer removes
# the identified weight of a 2 kg carriage; the true carriage weighs half
# (link_mass_factor 0.5), so the estimate reads 9.81 N more push than there
# is. Pressing with 12 N the true push is 2.2 N; when the reference eases
# to 9 N the tool leaves the table (a true push of -0.8 N cannot be), while
# the estimate, 9.81 N of phantom push, stays within 0.81 N of the
# reference: the estimate passes, the plant's truth fails, contact lost.
fmcc: 1
name: press_lift
description: A slider presses on a table; its observer's gravity model is twice the true weight.
sample_time: 1.0e-3

arm_types:
  - name: slider
    motors: [{name: Z, inertia: 1.0, torque_constant: 1.0, current_limit: 200.0}]
    coordinates: {z: Z}
    links: [{name: carriage, mass: 2.0, position: [0, 0, Z]}]
    chain: {joints: [{name: slide, type: prismatic, axis: [0, 0, 1], angle: Z}]}

arms:
  - {name: A, type: slider}

functions:
  - {name: press, kind: force, mode: z_A, unit: m, gains: {K_f: 0.3, K_v: 30.0}, reference: -12.0}

roles:
  - name: press
    functions: {press: 1}

observers:
  disturbance: {enabled: true, cutoff: 300.0}
  reaction_force: {cutoff: 100.0, gravity: 9.81}   # removes the identified 2 kg
  velocity: {cutoff: 1000.0}

simulation:
  duration: 2.0
  substeps: 5
  initial: {Z_A: 0.0005}         # 0.5 mm above the table
  plant:
    gravity: 9.81
    link_mass_factor: 0.5        # the true carriage: 1 kg
    springs:
      - {name: table, mode: z_A, rest: 0.0, stiffness: 5000.0, damping: 50.0}
  references:                    # 12 N down, easing to 9 N from 1.0 s to 1.3 s
    press: -12.0 + 3.0*min(max(t - 1.0, 0), 0.3)/0.3
  checks:
    - {kind: force, function: press, start: 0.5, tolerance: 2.0}
