"""Progress bars (tqdm) for long sweeps and simulations.

Drawn on stderr only when stderr is a terminal, so pipes, logs, ``--json``
output and the tests see nothing; at most ten redraws a second, and the bar
is cleared when the work ends.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator
from typing import TypeVar

T = TypeVar("T")
FORMAT = "{desc} [{bar:30}] {n_fmt}/{total_fmt} {elapsed}<{remaining}"


def _is_terminal(stream) -> bool:
    return bool(getattr(stream, "isatty", lambda: False)())


def progress(items: Iterable[T], label: str, stream=None) -> Iterator[T]:
    """Yield ``items``; meanwhile draw ``label [####    ] k/n`` on ``stream``
    (default stderr) when it is a terminal (fallback enumeration, workspace
    sampling)."""
    from tqdm import tqdm
    stream = sys.stderr if stream is None else stream
    if not _is_terminal(stream):
        yield from items
        return
    yield from tqdm(items, desc=label, file=stream, leave=False, mininterval=0.1, bar_format=FORMAT,
                    ascii=" #")


def progress_bar(total: int, description: str, stream=None):
    """A bar of ``total`` samples for a simulation (``.update(n)``,
    ``.close()``), drawn only once the run has taken a second."""
    stream = sys.stderr if stream is None else stream
    if not _is_terminal(stream):
        return _NoBar()
    from tqdm import tqdm
    return tqdm(total=total, desc=description, file=stream, disable=not _is_terminal(stream), delay=1.0,
                leave=False, mininterval=0.1, bar_format=FORMAT, ascii=" #")


class _NoBar:
    """What :func:`progress_bar` returns off a terminal: nothing drawn, and
    tqdm not even imported (a warm ``fmcc simulate`` counts its imports)."""
    disable = True
    n = 0

    def update(self, n: int = 1) -> None:
        self.n += n

    def close(self) -> None:
        pass
