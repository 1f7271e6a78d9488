"""Resolve: validated spec models → the frozen IR (:mod:`fmcc.model.ir`)."""
