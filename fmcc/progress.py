"""A progress bar for long sweeps (fallback enumeration, workspace sampling).

Drawn on stderr only when stderr is a terminal, so pipes, logs, ``--json``
output and the tests see nothing; at most ten redraws a second.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterable, Iterator, Sized
from typing import TypeVar

T = TypeVar("T")
WIDTH = 30


def progress(items: Iterable[T], label: str, stream=None) -> Iterator[T]:
    """Yield ``items``; meanwhile draw ``label [####    ] k/n`` on ``stream``
    (default stderr) when it is a terminal."""
    stream = sys.stderr if stream is None else stream
    if not getattr(stream, "isatty", lambda: False)():
        yield from items
        return
    items = list(items) if not isinstance(items, Sized) else items
    total, last = len(items), 0.0
    try:
        for done, item in enumerate(items):
            now = time.monotonic()
            if now - last >= 0.1:
                filled = WIDTH * done // max(total, 1)
                stream.write(f"\r{label} [{'#' * filled}{' ' * (WIDTH - filled)}] {done}/{total}")
                stream.flush()
                last = now
            yield item
    finally:
        stream.write("\r" + " " * (len(label) + WIDTH + 24) + "\r")
        stream.flush()
