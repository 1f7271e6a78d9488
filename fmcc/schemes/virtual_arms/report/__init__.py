"""The scheme's sections of fmcc report (html.py) and its plots (plot.py)."""
