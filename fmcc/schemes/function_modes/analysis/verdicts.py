"""The located lines of the analysis's failing verdicts: what ``fmcc
check`` prints on stderr, why ``compile`` refuses, and the simulation's
warning."""

from __future__ import annotations

from fmcc.schemes.function_modes.analysis.closed_loop import closed_loop_errors
from fmcc.schemes.function_modes.analysis.stability import stability_errors


def located_stability_errors(analysed) -> list[str]:
    """The located lines of every mode whose loop fails at the sample time,
    and of every role whose whole loop is unstable (``fmcc check``'s stderr,
    the compile's refusal, the simulation's warning)."""
    modes = stability_errors(analysed.ir, analysed.stability)
    errors = modes + closed_loop_errors(analysed.ir, analysed.closed_loops, modes_pass=not modes)
    return [str(analysed.loaded.locate(e)) for e in errors]
