"""Robot descriptions (URDF): located parsing, ``package://`` resolution,
serial chains and their forward kinematics as expression ASTs.

Shared floor: imports no scheme. A scheme turns a chain into its own arm
coordinates (docs/robots.md)."""
