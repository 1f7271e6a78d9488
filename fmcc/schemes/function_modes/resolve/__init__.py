"""Resolve: validated spec models → the frozen IR (:mod:`fmcc.schemes.function_modes.ir`)."""
