"""What the README states about behaviour that one table in the code decides."""

from __future__ import annotations

from conftest import ROOT


def test_readme_lists_every_status_bit():
    """The README's status table has every bit of the one table the C and the
    reference share, with its value."""
    from fmcc.schemes.function_modes.constants import STATUS_BITS
    readme = (ROOT / "README.md").read_text()
    for name, bit in STATUS_BITS.items():
        assert f"| {bit} | `{name}` |" in readme, name


def test_readme_lists_every_expression_function():
    from fmcc.spec.expr import CONSTANTS, FUNCTIONS
    readme = (ROOT / "README.md").read_text()
    listed = " ".join([*FUNCTIONS, *CONSTANTS])
    assert f"`{listed}`" in readme
