"""The closed loop's record (trajectory.py), whichever engine ran it, and the generated C as an engine (c.py)."""
