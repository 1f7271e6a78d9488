"""What a scheme offers beyond every scheme's commands is declared
(fmcc/scheme.py: ``capabilities``), not refused from a base class: the
command line refuses a command a scheme lacks before it starts, with one
line and exit 2, and a declared capability's methods are there."""

from __future__ import annotations

import subprocess
import sys

from fmcc.scheme import VERIFY, Campaigns
from fmcc.schemes import all_schemes

from conftest import ROOT


def test_a_declared_capability_has_its_methods():
    schemes = {s.name: s for s in all_schemes()}
    assert VERIFY in schemes["function_modes"].capabilities
    for scheme in schemes.values():
        assert (VERIFY in scheme.capabilities) == isinstance(scheme, Campaigns), scheme.name
        assert "fmcc" in scheme.plants


def test_a_capability_a_scheme_lacks_is_refused_before_it_starts(tmp_path):
    results = tmp_path / "results.jsonl"
    run = subprocess.run([sys.executable, "-m", "fmcc", "verify", str(ROOT / "specs" / "planar3_fig3a.yaml"),
                          "--samples", "2", "--results", str(results)],
                         capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert run.returncode == 2
    assert run.stderr.strip().splitlines() == [
        "fmcc verify: error: fmcc verify is not offered by the virtual_arms scheme (its optional "
        "capabilities: none)"]
    assert not results.exists() and list(tmp_path.iterdir()) == []
