# yaml-language-server: $schema=../../../schema/fmcc-spec.schema.json
# the URDF file does not exist
fmcc: 1
name: urdf_case
sample_time: 1.0e-3
arm_types:
  - name: two_link
    urdf:
      file: no_such_arm.urdf
      base: base
      tip: hand
      motor: {inertia: 0.1, torque_constant: 1.0, current_limit: 10.0}
    coordinates: {x: tip_x, z: tip_z}
arms:
  - {name: A, type: two_link}
functions:
  - {name: reach_x, kind: position, mode: x_A, gains: {K_p: 400.0, K_v: 40.0}}
  - {name: reach_z, kind: position, mode: z_A, gains: {K_p: 400.0, K_v: 40.0}}
roles:
  - name: reach
    functions: {reach_x: 1, reach_z: 2}
observers:
  disturbance: {enabled: true, cutoff: 300.0}
  reaction_force: {cutoff: 100.0}
  velocity: {cutoff: 1000.0}
configuration:
  nominal: {shoulder_A: 0.3, elbow_A: -0.6}
