# yaml-language-server: $schema=../schema/fmcc-spec.schema.json
# Fig. 3(b) of the virtual-arms paper: a three-joint planar arm (Table 1), no
# virtual arm (n = 1, the actual arm's end-effector only), Q2, the joint displacement (eq. 26).
# Values only drawn in the figure are chosen here (docs/virtual-arms.md).
fmcc: 1
scheme: virtual_arms
name: planar3_fig3b
description: "Fig. 3(b): Q2 = squared joint displacement from theta(0) + 1 (eq. 26)"
gravity: 0.0
links:
  - {name: link1, length: 0.8, mass: 1.0, center_of_mass: 0.4, inertia: 0.053333}
  - {name: link2, length: 1.5, mass: 1.2, center_of_mass: 0.75, inertia: 0.225}
  - {name: link3, length: 0.5, mass: 0.5, center_of_mass: 0.25, inertia: 0.0104166}
virtual_arms:
  - name: hand
    attach: {link: 3, fraction: 1.0}
    desired: [0.0, 1.5]
    W: [300.0, 100.0]
    B: [120.0, 160.0, 7.0]
potential:
  kind: joint_displacement
  epsilon: 1.0
lambda_dynamics: {g_max: 50.0, s0: 0.1, alpha: 1.0e-7, alpha_scaled_by_gprime: true}
initial:
  q: [2.967146, -2.792473, -1.091282]
simulation:
  duration: 10.0
  step: 0.001
  record_every: 20
