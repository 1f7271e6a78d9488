# fmcc identify's test of the torque constant (tests/function_modes/test_identify.py):
# excite_pair's motors, each pushing a load cell against a spring as it follows its
# multisine, on a true plant whose torque constants are off nominal
fmcc: 1
name: excite_pair_sensor
sample_time: 1.0e-4
motors:
  - {name: A, inertia: 0.5, torque_constant: 2.0, current_limit: 25.0}
  - {name: B, inertia: 0.5, torque_constant: 2.0, current_limit: 25.0}
arms:
  - name: robot_A
    coordinates: {x_A: A}
  - name: robot_B
    coordinates: {x_B: B}
functions:
  - {name: pa, kind: position, mode: x_A, gains: {K_p: 600.0, K_v: 70.0}, reference: 0.0}
  - {name: pb, kind: position, mode: x_B, gains: {K_p: 600.0, K_v: 70.0}, reference: 0.0}
roles:
  - name: excite
    functions: {pa: 1, pb: 2}
observers:
  disturbance: {enabled: true, cutoff: 500.0}
  reaction_force: {cutoff: 200.0}
  velocity: {cutoff: 2000.0}
configuration:
  nominal: {A: 0.0, B: 0.0}
simulation:
  duration: 6.0
  substeps: 10
  initial: {A: 0.0, B: 0.0}
  plant:
    motors:
      A: {inertia: 0.6, viscous: 2.0, coulomb: 0.5, torque_constant: 2.3}
      B: {inertia: 0.4, viscous: 3.0, coulomb: 0.8, torque_constant: 1.7}
    springs:
      - {name: cell_A, mode: x_A, rest: 0.0, stiffness: 800.0, damping: 4.0, one_sided: false}
      - {name: cell_B, mode: x_B, rest: 0.0, stiffness: 1200.0, damping: 2.0, one_sided: false}
  references:
    pa: 0.02*sin(2*pi*0.7*t) + 0.01*sin(2*pi*2.3*t + 1) + 0.005*sin(2*pi*5.1*t + 2)
    pb: 0.02*sin(2*pi*0.9*t + 0.5) + 0.01*sin(2*pi*3.1*t + 1.5) + 0.005*sin(2*pi*6.7*t)
