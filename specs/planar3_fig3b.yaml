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
# lambda = g(s) falls from g(2) = 88.1 as the hand nears X* (eqs. 17-19, alpha constant), so
# the pull of Q2 fades and the hand reaches X*. Fig. 3 draws these values, this copy lacks
# them: chosen by benchmarks/fig3_lambda_search.py (docs/virtual-arms.md)
lambda_dynamics: {g_max: 100.0, s0: 2.0, alpha: 0.5, alpha_scaled_by_gprime: false}
initial:
  q: [2.967146, -2.792473, -1.091282]
simulation:
  duration: 40.0
  step: 0.001
  record_every: 20
