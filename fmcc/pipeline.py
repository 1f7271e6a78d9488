"""The compiler's chain, in order (DESIGN.md, "Pipeline"):

1. load     — :func:`fmcc.spec.load.load`: YAML → located data → pydantic models
2. resolve  — :func:`fmcc.model.resolve.resolve`: models → frozen IR
3. derive   — :func:`fmcc.derive.derive`: IR → CasADi functions, exact matrices
4. analyse  — rank condition per role (eq. 9), fallback table (Section III-C)
5. generate — :func:`fmcc.codegen.generate.generate`: → C sources and build files
6. verify   — :mod:`fmcc.verify`: build the generated directory, run it, compare

Each stage is a function from one immutable value to the next; this module
only composes them and turns the analysis' findings into errors.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from fmcc.analysis.rank import RankReport, WorkspaceReport, check_rank, workspace_rank
from fmcc.analysis.table import FallbackEntry, fallback_table
from fmcc.derive import DerivedSystem, derive
from fmcc.errors import SpecError, VerificationError
from fmcc.model.resolve import resolve
from fmcc.spec.load import LoadedSpec, load


@dataclass(frozen=True)
class Analysed:
    loaded: LoadedSpec
    derived: DerivedSystem
    ranks: tuple[RankReport, ...]
    fallbacks: tuple[FallbackEntry, ...]
    workspace: tuple[WorkspaceReport, ...]

    @property
    def ir(self):
        return self.derived.ir


def rank_error(report: RankReport, role_path) -> SpecError | None:
    """The located error for a role that violates eq. 9, or None."""
    path = role_path + ("functions",)
    if report.N < report.M:
        return SpecError(path, f"role '{report.role}' has {report.N} functions for M = {report.M} "
                         f"motors: the rank condition (eq. 9) needs {report.M}; add "
                         f"{report.M - report.N} function(s) with independent modes")
    if report.N > report.M:
        halted = ", ".join(f"'{n}'" for n in report.halted)
        return SpecError(path + (report.halted[0],), f"role '{report.role}' has {report.N} "
                         f"functions for M = {report.M} motors: the lowest-priority {halted} "
                         "would be halted (eq. 9); remove it from the role", at_key=True)
    if report.rank < report.M:
        names = ", ".join(f"'{n}'" for n in report.dependent)
        how = "exactly" if report.exact else f"at q = {list(report.q_r)}"
        return SpecError(path + (report.dependent[0],),
                         f"role '{report.role}': fTr has rank {report.rank} < M = {report.M} "
                         f"({how}): the mode of {names} depends on higher-priority functions; "
                         "add a function with an independent mode in its place", at_key=True)
    return None


def analyse(path: str | Path, overrides=(), depth: int = 2) -> Analysed:
    """Load, resolve, derive and analyse one spec; errors are located."""
    loaded = load(path, overrides)
    try:
        ir = resolve(loaded.spec)
        derived = derive(ir)
        ranks = tuple(check_rank(derived, role) for role in ir.roles)
        for report, role in zip(ranks, ir.roles):
            error = rank_error(report, role.path)
            if error:
                raise error
    except SpecError as error:
        raise loaded.locate(error) from None
    return Analysed(loaded, derived, ranks, tuple(fallback_table(derived, depth)),
                    tuple(workspace_rank(derived)))


def require_fallbacks(analysed: Analysed) -> None:
    """Exit-1 failure when a limit finds no function to displace."""
    failed = [e for e in analysed.fallbacks if not e.rank_ok]
    if failed:
        lines = [f"role '{e.role}': no function can make room for limit '{e.failed}' "
                 f"(exceptions {', '.join(e.exceptions)})" for e in failed]
        raise VerificationError("; ".join(lines))


def generate_files(analysed: Analysed) -> dict[str, str]:
    from fmcc.codegen.generate import generate
    from fmcc.codegen.fingerprint import HASH_FILE, fingerprint
    require_fallbacks(analysed)
    files = generate(analysed.derived, list(analysed.fallbacks))
    files[HASH_FILE] = fingerprint(analysed.loaded.spec)
    return files
