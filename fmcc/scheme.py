"""What a scheme provides (DESIGN.md, "Schemes").

A scheme is one paper's way of turning a spec into a controller: the
function-mode scheme of Tsuji, Ohnishi and Šabanović, the virtual-arm scheme
of Tsuji, Nakayama and Ito. Each lives in its own folder under
``fmcc/schemes/`` and exposes one :class:`Scheme` object named ``SCHEME`` in
its ``scheme`` module; :mod:`fmcc.schemes` is the table that finds it by the
spec's ``scheme:`` value. The command line is written once against this
interface: it loads a spec once, picks its scheme once and calls these
methods, which pass values forward only (load → analyse → generate → write).

Nothing here imports a scheme.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pydantic

from fmcc.errors import Refused  # the schemes raise it from here too
from fmcc.spec.load import LoadedSpec


@dataclass(frozen=True)
class Options:
    """Command-line choices a scheme's analysis may use."""
    #: the largest set of simultaneous limits in the fallback table
    depth: int = 2


@dataclass
class SimulationRun:
    """One closed-loop run: the figures of ``simulate --json`` and how to
    show them."""
    figures: dict
    passed: bool
    text: str
    #: CSV header names and rows (one per recorded sample)
    columns: list[str] = field(default_factory=list)
    table: Any = None
    #: draws the run's plots into one PNG file
    plot: Any = None


#: what a scheme may offer beyond check, compile, simulate, bench and report
#: (every scheme's): fmcc verify's campaigns (the :class:`Campaigns` methods)
VERIFY = "verify"
#: ``fmcc identify``: estimates from logs (the scheme's ``identify``)
IDENTIFY = "identify"
#: ``fmcc excite``: an excitation plan (the scheme's ``excitation_plan``)
EXCITE = "excite"
#: ``fmcc replay``: a log through the generated step (the scheme's ``replay_log``)
REPLAY = "replay"
#: ``fmcc simulate --log``: the run as a log of its motors' positions and currents
LOG = "log"


class Scheme(ABC):
    #: the spec's ``scheme:`` value (the function-mode scheme is also the
    #: scheme of a spec that has no ``scheme`` key)
    name: str
    #: the optional capabilities the scheme has, declared (VERIFY: it is a
    #: :class:`Campaigns` too), so that the command line refuses what a
    #: scheme lacks before it starts; the plants are declared in ``plants``
    capabilities: frozenset[str] = frozenset()
    #: the pydantic model of a whole spec file
    spec_model: type[pydantic.BaseModel]
    #: the plants ``simulate --plant`` accepts
    plants: tuple[str, ...] = ("fmcc",)

    @abstractmethod
    def analyse(self, loaded: LoadedSpec, options: Options = Options()) -> Any:
        """resolve → derive → analyse; errors are located in the spec."""

    @abstractmethod
    def check_report(self, analysed) -> dict:
        """The JSON of ``fmcc check --json`` (keys fixed by DESIGN.md)."""

    @abstractmethod
    def check_text(self, report: dict) -> str:
        """The human-readable form of :meth:`check_report`."""

    @abstractmethod
    def check_passed(self, report: dict) -> bool:
        """Whether ``fmcc check`` exits 0 (else 1)."""

    def expand(self, spec, document):
        """(spec, document) with what the spec declares in short written out
        in full (a bilateral pair's functions, docs/bilateral.md), and the
        document's aliases from the written-out paths to the declaration's,
        so that an error in what was written out is located at the short
        declaration and names it; unchanged by default."""
        return spec, document

    def sources(self, loaded) -> list:
        """The files besides the spec that a compile reads (the URDFs its
        arms name), found without analysing it: their bytes enter the
        fingerprint of ``fmcc.hash``."""
        return []

    def check_failures(self, report: dict) -> list[str]:
        """The located lines (``FILE:LINE:COL: PATH: message``) ``fmcc
        check`` prints on stderr for what fails, at the spec's field to change."""
        return []

    @abstractmethod
    def generate(self, analysed, verify: bool = True) -> dict[str, str]:
        """Every file of the generated directory, by name (``fmcc.hash``
        excepted: the command line adds it). ``verify``: refuse (exit 1) a
        controller the analysis finds would not work; off only for
        simulation, which shows what it does."""

    @abstractmethod
    def simulate(self, loaded: LoadedSpec, plant: str = "fmcc", engine: str = "c",
                 frames: Path | None = None, drives: bool = False) -> SimulationRun:
        """The spec's scenario in closed loop (``fmcc simulate``): ``engine``
        ``c`` runs the generated C from the cache (:mod:`fmcc.engine`; a warm
        run analyses no more than its figures need), ``reference`` the NumPy
        reference. On another simulator's ``plant``: ``frames``, a directory
        for its rendered frames; ``drives``, the limit drives as well."""

    @abstractmethod
    def bench(self, analysed, files: dict[str, str], steps: int) -> dict:
        """``fmcc bench``: times and sizes of the generated step."""

    @abstractmethod
    def bench_target(self, analysed, files: dict[str, str], target) -> dict:
        """``fmcc bench --target``: the controller's size, state, stack and
        instructions per step on an embedded target (fmcc/targets.py)."""

    @abstractmethod
    def report_sections(self, analysed, check: dict, plant: str = "fmcc") -> list[str]:
        """The HTML sections of ``fmcc report`` (analysis and simulation;
        ``plant``: another simulator's run as well, one of :attr:`plants`)."""


class Campaigns(ABC):
    """The VERIFY capability: ``fmcc verify``'s Monte Carlo campaigns of a
    spec's uncertainty section (docs/verify.md)."""

    @abstractmethod
    def verify(self, loaded, analyse, samples: int, seed: int, scheduler, workers, batch,
               results, resume: bool, timeout: float, plant: str = "fmcc") -> dict:
        """The campaign's statistics, its samples run on ``plant`` (one of
        :attr:`Scheme.plants`)."""

    @abstractmethod
    def replay(self, loaded, analyse, seed: int, index: int, plant: str = "fmcc") -> SimulationRun:
        """``fmcc verify --replay SEED:INDEX``: one sample with its trajectory."""

    @abstractmethod
    def verify_report(self, loaded, analyse, summary: dict, results, plant: str = "fmcc") -> str:
        """``fmcc verify --report``: the campaign's HTML page."""


def require(scheme: Scheme, capability: str, command: str) -> None:
    """A Refused (exit 2, one line) where ``scheme`` lacks ``capability``."""
    if capability not in scheme.capabilities:
        offering = ", ".join(sorted(scheme.capabilities)) or "none"
        raise Refused(f"{command} is not offered by the {scheme.name} scheme (its optional "
                      f"capabilities: {offering})")


#: the oldest mujoco whose API the function scheme's MuJoCo plant uses:
#: ``ten_J``'s sparse layout on the model (``ten_J_rowadr``, ``ten_J_rownnz``,
#: ``ten_J_colind`` moved from mjData to mjModel in MuJoCo 3.6.0); the
#: virtual-arm scheme's plant reads none of it, and keeps 3.1
MUJOCO_MINIMUM = (3, 6)


def require_mujoco(minimum: tuple[int, int] = MUJOCO_MINIMUM) -> None:
    """A Refused (exit 2, one line) without the mujoco package, or with one
    older than ``minimum`` (whose first use would otherwise be an
    AttributeError deep in a run). The version is the installed
    distribution's, else the module's own ``__version__``."""
    import importlib.metadata
    import importlib.util
    import re
    wanted = ".".join(map(str, minimum))
    try:
        version = importlib.metadata.version("mujoco")
    except importlib.metadata.PackageNotFoundError:
        if importlib.util.find_spec("mujoco") is None:
            raise Refused(f"--plant mujoco needs the mujoco package: pip install 'mujoco>={wanted}'") from None
        import mujoco
        version = str(getattr(mujoco, "__version__", "0"))
    found = tuple(int(part) for part in re.findall(r"\d+", version)[:2])
    if found < minimum:
        raise Refused(f"--plant mujoco needs mujoco>={wanted}, and {version} is installed: "
                      f"pip install -U 'mujoco>={wanted}'")


def compile_files(analysed, verify: bool = True) -> dict[str, str]:
    """The whole generated directory of an analysed spec: the scheme's files
    and ``fmcc.hash``, the fingerprint of what they were compiled from and
    the hash of each."""
    from fmcc.codegen.fingerprint import HASH_FILE, fingerprint, hash_file
    loaded = analysed.loaded
    files = loaded.scheme.generate(analysed, verify)
    files[HASH_FILE] = hash_file(fingerprint(loaded.spec, loaded.scheme.sources(loaded)), files)
    return files
