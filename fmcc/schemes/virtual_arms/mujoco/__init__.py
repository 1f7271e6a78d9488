"""The MuJoCo plant: the MJCF model (model.py), the loop that steps it (loop.py) and the comparison's command line (compare.py)."""
