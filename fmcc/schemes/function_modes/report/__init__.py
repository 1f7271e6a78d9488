"""What fmcc check prints (check.py) and the scheme's sections of fmcc report (html.py)."""
