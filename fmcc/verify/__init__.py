"""Verify: build a generated directory, run its harness, compare it with the
NumPy reference back-to-back."""
