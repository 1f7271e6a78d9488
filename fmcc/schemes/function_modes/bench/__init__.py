"""fmcc bench: the generated step's cost (cost.py) and the scaling benchmark's synthetic specs (scale.py)."""
