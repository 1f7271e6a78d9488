"""The NumPy reference of the runtime step: the oracle the generated C is
compared against (back-to-back)."""
