"""fmcc, the function-mode controller compiler.

Turns a YAML description of robots, their control functions, priorities and
performance limits into verified, embeddable C (Tsuji, Ohnishi, Šabanović,
IEEE TIE 2007). The pipeline is in :mod:`fmcc.schemes.function_modes.pipeline`.
"""

__version__ = "0.1.0"

#: the exit code of a command that Ctrl-C stopped (128 + SIGINT, as a shell
#: reports a process the signal ended)
INTERRUPTED = 130

#: True once Ctrl-C was pressed, set by the command's SIGINT handler
#: (fmcc/__main__.py): fmcc.cli takes an error raised after a press for the
#: interrupt (a library may have turned it into one), not for the spec's
PRESSED: list[bool] = []


def interrupted(argv: list[str]) -> int:
    """Print the one line of a command that Ctrl-C stopped, ``fmcc CMD:
    interrupted`` (CMD: the first argument that is not an option), and
    return :data:`INTERRUPTED`. Here, in the package's own module, because
    the interrupt may land while anything else of fmcc is still importing
    (fmcc/__main__.py), and this module is loaded first."""
    import sys
    command = next((a for a in argv if not a.startswith("-")), None)
    print(f"fmcc {command}: interrupted" if command else "fmcc: interrupted", file=sys.stderr)
    return INTERRUPTED
