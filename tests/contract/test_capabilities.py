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


def test_a_log_of_a_virtual_arm_run_is_refused_before_the_run_even_when_cached(tmp_path, monkeypatch):
    """Before: a cached run (no spec loaded) ran the harness, then refused."""
    import fmcc.engine
    from conftest import run_in_process
    spec, log = ROOT / "specs" / "planar3_fig3a.yaml", tmp_path / "run.csv"
    assert run_in_process("simulate", spec).returncode == 0       # the entry in the cache
    ran = []
    original = fmcc.engine.run_trajectory
    monkeypatch.setattr(fmcc.engine, "run_trajectory", lambda *a, **k: ran.append(a) or original(*a, **k))
    done = run_in_process("simulate", spec, "--log", log)
    assert (done.returncode, done.stderr) == (2, "fmcc simulate: error: fmcc simulate --log is not offered by "
                                                 "the virtual_arms scheme (its optional capabilities: none)\n")
    assert not ran and not log.exists()
