# yaml-language-server: $schema=../schema/fmcc-spec.schema.json
# Fig. 3(c) of the virtual-arms paper: a three-joint planar arm (Table 1), no
# virtual arm (n = 1, the actual arm's end-effector only), Q3, the manipulability, maximised (eq. 27).
# Values only drawn in the figure are chosen here (docs/virtual-arms.md).
fmcc: 1
scheme: virtual_arms
name: planar3_fig3c
description: "Fig. 3(c): Q3 = manipulability + 1 (eq. 27), maximised"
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
  kind: manipulability
  epsilon: 1.0
# lambda = g(s) falls from g(2) = 176.2 as the hand nears X* (eqs. 17-19 as printed, alpha
# constant), so the push of Q3 fades and the hand reaches X*. Fig. 3 draws these values, this
# copy lacks them: chosen by benchmarks/fig3_lambda_search.py (docs/virtual-arms.md)
lambda_dynamics: {g_max: 200.0, s0: 2.0, alpha: 1.5, alpha_scaled_by_gprime: false}
initial:
  q: [2.967146, -2.792473, -1.091282]
simulation:
  duration: 40.0
  step: 0.001
  record_every: 20
