"""Analyse: rank condition per role (eq. 9) and priority fallbacks (Section III-C)."""
