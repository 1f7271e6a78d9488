# yaml-language-server: $schema=../../../schema/fmcc-spec.schema.json
# The smallest system fmcc accepts: one linear motor and one position
# function on it (M = 1). Its C must build at every optimisation level
# (issue 27: at -O2, gcc saw the 1 x 1 block solve's scratch as maybe unset).
fmcc: 1
name: one_motor
sample_time: 1.0e-4
motors:
  - {name: A, inertia: 0.5, torque_constant: 2.0, current_limit: 25.0}
arms:
  - name: robot_A
    coordinates: {x_A: A}
functions:
  - name: move
    kind: position
    mode: x_A
    gains: {K_p: 600.0, K_v: 70.0}
    reference: 0.0
roles:
  - name: hold
    functions: {move: 1}
observers:
  disturbance: {enabled: true, cutoff: 500.0}
  reaction_force: {cutoff: 200.0}
  velocity: {cutoff: 2000.0}
configuration:
  nominal: {A: 0.0}
simulation:
  duration: 0.3
  substeps: 4
  initial: {A: 0.0}
