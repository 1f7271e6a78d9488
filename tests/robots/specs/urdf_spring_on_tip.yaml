# yaml-language-server: $schema=../../../schema/fmcc-spec.schema.json
# A regression spec of issue 27's random specs (tests/generated_c/
# test_random_specs.py): a URDF arm (tests/robots/invalid/two_link.urdf)
# pressed by a spring on its tip's x, a mode not linear in the motors.
# fmcc check accepts it and the harness' own plant has the spring, but
# fmcc compile refuses it (exit 2, no location): every arm has a chain, so
# compile writes the MuJoCo model, which has springs only as tendons.
fmcc: 1
name: urdf_spring_on_tip
sample_time: 1.0e-3
arm_types:
  - name: two_link
    urdf:
      file: ../invalid/two_link.urdf
      base: base
      tip: hand
      motor: {inertia: 0.1, torque_constant: 1.0, current_limit: 10.0}
      limits: {position: false}
    coordinates: {x: tip_x, z: tip_z}
arms:
  - {name: A, type: two_link}
functions:
  - {name: reach_x, kind: position, mode: x_A, gains: {K_p: 400.0, K_v: 40.0}, reference: 0.5254}
  - {name: reach_z, kind: position, mode: z_A, gains: {K_p: 400.0, K_v: 40.0}, reference: 0.0852}
roles:
  - name: reach
    functions: {reach_x: 1, reach_z: 2}
observers:
  disturbance: {enabled: true, cutoff: 300.0}
  reaction_force: {cutoff: 100.0}
  velocity: {cutoff: 1000.0}
configuration:
  nominal: {shoulder_A: 0.3, elbow_A: -0.6}
simulation:
  duration: 0.3
  initial: {shoulder_A: 0.3, elbow_A: -0.6}
  plant:
    springs:
      - {name: wall, mode: x_A, rest: 0.53, stiffness: 200.0, damping: 1.0}
