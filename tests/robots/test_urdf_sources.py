"""A URDF is part of what a spec is compiled from: editing it makes a
compiled directory out of date (its bytes are in ``fmcc.hash``'s
fingerprint) and a cached simulation entry stale (the entry records its
hash), though the spec's own bytes did not change."""

from __future__ import annotations

import shutil
from pathlib import Path

from conftest import run_in_process

CASES = Path(__file__).resolve().parent / "invalid"


def _case(tmp_path: Path) -> tuple[Path, Path]:
    for name in ("valid.yaml", "two_link.urdf"):
        shutil.copy(CASES / name, tmp_path / name)
    return tmp_path / "valid.yaml", tmp_path / "two_link.urdf"


def _nudge(urdf: Path) -> None:
    """Lengthen the first origin's offset: a different robot, same spec."""
    text = urdf.read_text()
    at = text.index('xyz="') + len('xyz="')
    urdf.write_text(text[:at] + "0.001 " + text[at:].split(" ", 1)[1])


def test_an_edited_urdf_makes_the_compiled_directory_out_of_date(tmp_path):
    spec, urdf = _case(tmp_path)
    out = tmp_path / "out"
    assert run_in_process("compile", spec, "-o", out).returncode == 0
    again = run_in_process("compile", spec, "-o", out)
    assert "up to date" in again.stdout
    before = (out / "fmcc.hash").read_text()
    _nudge(urdf)
    rebuilt = run_in_process("compile", spec, "-o", out)
    assert rebuilt.returncode == 0 and "up to date" not in rebuilt.stdout, rebuilt.stdout
    assert (out / "fmcc.hash").read_text() != before


def test_an_edited_urdf_makes_the_cached_entry_stale(tmp_path):
    from fmcc.codegen.fingerprint import file_digest
    from fmcc.engine import FigurePlan
    spec, urdf = _case(tmp_path)
    plan = FigurePlan("m:f", None, 1, "d", ((str(urdf), file_digest(urdf)),))
    assert plan.fresh()
    _nudge(urdf)
    assert not plan.fresh()
    urdf.unlink()
    assert not plan.fresh()
