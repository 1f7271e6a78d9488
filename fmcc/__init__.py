"""fmcc, the function-mode controller compiler.

Turns a YAML description of robots, their control functions, priorities and
performance limits into verified, embeddable C (Tsuji, Ohnishi, Šabanović,
IEEE TIE 2007). The pipeline is in :mod:`fmcc.schemes.function_modes.pipeline`.
"""

__version__ = "0.1.0"
