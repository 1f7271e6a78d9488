# yaml-language-server: $schema=../schema/fmcc-spec.schema.json
# Fig. 5(c) of the virtual-arms paper: a five-joint planar arm (Table 2),
# g_max = 50, s0 = 0.1, alpha = 1e-7 g'(s) (Section 4.2). The initial posture,
# the goal, W and B are only drawn in the figure or not given: chosen here
# (docs/virtual-arms.md).
fmcc: 1
scheme: virtual_arms
name: planar5_fig5c
description: "Fig. 5(c): n = 10, nine virtual arms are sent to the first joint while the actual arm goes to the goal"
gravity: 0.0
links:
  - {name: link1, length: 0.4, mass: 1.0, center_of_mass: 0.2, inertia: 0.013333}
  - {name: link2, length: 0.4, mass: 1.0, center_of_mass: 0.2, inertia: 0.013333}
  - {name: link3, length: 0.4, mass: 1.0, center_of_mass: 0.2, inertia: 0.013333}
  - {name: link4, length: 0.4, mass: 1.0, center_of_mass: 0.2, inertia: 0.013333}
  - {name: link5, length: 0.4, mass: 1.0, center_of_mass: 0.2, inertia: 0.013333}
virtual_arms:
  - name: mid1
    attach: {link: 1, fraction: 0.5}
    desired: [0, 0]
    W: [300.0, 300.0]
    B: [1.0, 1.0, 1.0, 1.0, 1.0]
  - name: mid2
    attach: {link: 2, fraction: 0.5}
    desired: [0, 0]
    W: [300.0, 300.0]
    B: [1.0, 1.0, 1.0, 1.0, 1.0]
  - name: joint2
    attach: {joint: 2}
    desired: [0, 0]
    W: [300.0, 300.0]
    B: [1.0, 1.0, 1.0, 1.0, 1.0]
  - name: mid3
    attach: {link: 3, fraction: 0.5}
    desired: [0, 0]
    W: [300.0, 300.0]
    B: [1.0, 1.0, 1.0, 1.0, 1.0]
  - name: joint3
    attach: {joint: 3}
    desired: [0, 0]
    W: [300.0, 300.0]
    B: [1.0, 1.0, 1.0, 1.0, 1.0]
  - name: mid4
    attach: {link: 4, fraction: 0.5}
    desired: [0, 0]
    W: [300.0, 300.0]
    B: [1.0, 1.0, 1.0, 1.0, 1.0]
  - name: joint4
    attach: {joint: 4}
    desired: [0, 0]
    W: [300.0, 300.0]
    B: [1.0, 1.0, 1.0, 1.0, 1.0]
  - name: mid5
    attach: {link: 5, fraction: 0.5}
    desired: [0, 0]
    W: [300.0, 300.0]
    B: [1.0, 1.0, 1.0, 1.0, 1.0]
  - name: joint5
    attach: {joint: 5}
    desired: [0, 0]
    W: [300.0, 300.0]
    B: [1.0, 1.0, 1.0, 1.0, 1.0]
  - name: hand
    attach: {link: 5, fraction: 1.0}
    desired: [1, 0.8]
    W: [3000.0, 3000.0]
    B: [10.0, 10.0, 10.0, 10.0, 10.0]
potential:
  kind: none
  epsilon: 1.0
lambda_dynamics: {g_max: 50.0, s0: 0.1, alpha: 1.0e-7, alpha_scaled_by_gprime: true}
initial:
  q: [1.0, 0.5, 0.5, 0.5, 0.5]
simulation:
  duration: 30.0
  step: 0.0005
  record_every: 100
