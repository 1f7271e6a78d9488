"""The MuJoCo comparison of a spec file, from the shell:
``python -m fmcc.schemes.virtual_arms.mujoco_compare SPEC [--substeps K]``
prints the JSON of :func:`fmcc.schemes.virtual_arms.mujoco.loop.compare`
(the same as ``fmcc simulate SPEC --plant mujoco --json``).

It loads a spec file, so it needs the scheme's façade (scheme.py), which
itself imports mujoco_loop.py for ``--plant mujoco``: this entry point sits
above both, and the imports stay acyclic.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from fmcc.schemes.virtual_arms.mujoco.loop import compare_analysed
from fmcc.schemes.virtual_arms.scheme import analyse


def compare_spec(spec: str | Path, overrides=(), substeps: int = 1) -> dict:
    """Compile ``spec`` into a temporary directory, build the harness and the
    library, and compare MuJoCo's loop with fmcc's (mujoco_loop.compare)."""
    return compare_analysed(analyse(spec, overrides), substeps)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m fmcc.schemes.virtual_arms.mujoco_compare",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("spec")
    parser.add_argument("--substeps", type=int, default=1, help="MuJoCo steps per control sample")
    args = parser.parse_args(argv)
    print(json.dumps(compare_spec(args.spec, substeps=args.substeps), indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
