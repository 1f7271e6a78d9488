"""Analyse: which case of Section 3.3 a configuration is in (cases.py)."""
