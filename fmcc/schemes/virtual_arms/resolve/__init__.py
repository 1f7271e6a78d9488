"""Resolve: validated spec models → the frozen IR (:mod:`fmcc.schemes.virtual_arms.ir`)."""
