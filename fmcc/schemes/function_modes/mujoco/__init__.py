"""The MuJoCo plant: the MJCF model of the spec's chains (model.py) and the loop that steps it under the generated harness (loop.py)."""
