# yaml-language-server: $schema=../schema/fmcc-spec.schema.json
# Acceleration-based bilateral control (the paper's references [13], [15]):
# an operator pushes a master, a linear motor; a slave, the same motor, follows
# it into a 2 kN/m wall, and the operator feels the wall. In function terms
# (docs/bilateral.md) the pair is two functions: position on the differential
# mode x_m - x_s -> 0, and force on the common mode f_m + f_s -> 0, each with
# the DOB and the RFOB. `bilateral:` writes both out.
fmcc: 1
name: bilateral_1d
description: A master and a slave linear motor in bilateral control, the slave against a 2 kN/m wall.
sample_time: 1.0e-4            # s (10 kHz)

motors:                         # linear motors: inertia in kg, K_tn in N/A
  - {name: M, inertia: 0.5, torque_constant: 2.0, current_limit: 25.0}
  - {name: S, inertia: 0.5, torque_constant: 2.0, current_limit: 25.0}

arms:
  - name: master
    coordinates: {x_m: M}
    chain: {joints: [{name: slide, type: prismatic, axis: [1, 0, 0], angle: M}]}   # for MuJoCo
  - name: slave
    coordinates: {x_s: S}
    chain: {joints: [{name: slide, type: prismatic, axis: [1, 0, 0], angle: S}]}

bilateral:
  - name: teleop                # functions teleop_position_x_m and teleop_force_x_m
    pairs: {x_m: x_s}           # master coordinate: slave coordinate
    unit: m
    position: {gains: {K_p: 10000.0, K_v: 200.0}}        # 10 Hz, damping 0.7 on the mode
    # the force loop in contact with the wall (its stiffness on the common
    # mode): 5 Hz keeps the margins in free space and in contact; 20 Hz
    # leaves a gain margin of 5.3 dB in free space (docs/bilateral.md)
    force: {gains: {bandwidth_hz: 5.0, damping: 0.7}}
    figures:                    # where the scenario below gives the field's figures (docs/bilateral.md)
      operationality: {start: 0.5, stop: 1.5, amplitude: 0.01}   # free motion, a 1 Hz tone; the force for 1 cm
      force_tracking: {start: 2.8, stop: 3.6}                   # on the wall, a 10 Hz tone

roles:
  - name: bilateral
    functions: {teleop_position_x_m: 1, teleop_force_x_m: 2}

observers:                      # cutoffs in rad/s
  disturbance: {enabled: true, cutoff: 2000.0}
  reaction_force: {cutoff: 2000.0}
  velocity: {cutoff: 5000.0}

configuration:
  nominal: {M: 0.0, S: 0.0}

simulation:
  duration: 5.0
  initial: {M: 0.0, S: 0.0}
  plant:
    motors:                     # the true plant: rotors 10 % off nominal, friction
      M: {inertia: 0.55, viscous: 1.0, coulomb: 0.1}
      S: {inertia: 0.45, viscous: 2.0, coulomb: 0.1}
    springs:                    # the wall, 1 cm ahead of the slave: it pushes back when x_s > 0.01
      - {name: wall, mode: -x_s, rest: -0.01, stiffness: 2000.0, damping: 5.0}
    external_forces:            # the operator on the master, a force profile:
      # 0-1.5 s, free motion: a 0.5 N cosine at 1 Hz (a cosine: the free
      #   master's velocity has no mean, so it does not drift into the wall);
      # from 1.5 s, a 5 N push ramped over 0.3 s, the slave on the wall;
      # 2.6-3.6 s, a 1 N sine at 10 Hz on top of it (ten whole periods);
      # from 3.6 s, the push alone: at rest on the wall
      - coordinate: x_m
        force: >-
          0.5*cos(2*pi*t)*min(max((1.5 - t)*1000, 0), 1)
          + 5*min(max(t - 1.5, 0)/0.3, 1)
          + sin(2*pi*10*max(t - 2.6, 0))*min(max((3.6 - t)*1000, 0), 1)
  checks:                       # at rest against the wall (from 4.0 s)
    - {kind: force, function: teleop_force_x_m, start: 4.0, tolerance: 0.1}
    - {kind: position, function: teleop_position_x_m, start: 4.0, tolerance: 1.0e-5}
