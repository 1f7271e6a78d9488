"""The virtual-arm scheme's chain (DESIGN.md, "Pipeline"):

1. load     — :func:`fmcc.spec.load.load` (the model picked by ``scheme``)
2. resolve  — :func:`fmcc.varm.resolve.resolve`: models → frozen VarmSystem
3. derive   — :func:`fmcc.varm.derive.derive`: CasADi functions
4. analyse  — :func:`fmcc.varm.analysis.case_reports`: Section 3.3's cases
5. generate — :func:`fmcc.varm.codegen.generate`: C sources and build files
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from fmcc.errors import SpecError
from fmcc.spec.load import LoadedSpec, load
from fmcc.varm.analysis import CaseReport, case_reports
from fmcc.varm.derive import DerivedVarm, derive
from fmcc.varm.ir import VarmSystem
from fmcc.varm.resolve import resolve


@dataclass(frozen=True)
class AnalysedVarm:
    loaded: LoadedSpec
    derived: DerivedVarm
    cases: tuple[CaseReport, CaseReport]

    @property
    def system(self) -> VarmSystem:
        return self.derived.system


def analyse_loaded(loaded: LoadedSpec) -> AnalysedVarm:
    try:
        system = resolve(loaded.spec)
        derived = derive(system)
    except SpecError as error:
        raise loaded.locate(error) from None
    return AnalysedVarm(loaded, derived, case_reports(system))


def analyse(path: str | Path, overrides=()) -> AnalysedVarm:
    return analyse_loaded(load(path, overrides))


def generate_files(analysed: AnalysedVarm) -> dict[str, str]:
    from fmcc.varm.codegen import generate
    return generate(analysed.derived)
