"""The harness plan: what the generated harness runs and expects, decided before code generation: the limit drives (drives.py) and the scenario's measured steps (steps.py)."""
