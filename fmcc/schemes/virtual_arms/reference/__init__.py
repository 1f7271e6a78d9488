"""The NumPy reference: the controller and arm (step.py) and the RK4 closed loop (simulate.py)."""
