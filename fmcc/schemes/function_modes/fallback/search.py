"""The priority fallback of performance-limit functions (Section III-C).

One routine, used at compile time here and in C at run time
(``fmcc/runtime/fmcc_modes_limits.h``, ``fallback``): for each exceeded limit in
limit-priority order, try the role's task functions from the lowest priority
upward; the first whose row can be replaced by the limit's row while keeping
the rank condition (eq. 9) wins — cvxpy's ordered solver fallback, in shape.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Collection, Sequence, TypeVar

Row = TypeVar("Row")


@dataclass(frozen=True)
class Substitution:
    """Limit ``limit`` took the row of the role's slot ``slot``; the row and
    the hold command there are those of ``holder``: the limit itself, or, for
    a velocity limit and the position limit on its joint engaged together,
    the position limit, whose hold implies the velocity limit's (both share
    one slot)."""
    limit: int
    slot: int
    holder: int = -1

    def __post_init__(self):
        if self.holder < 0:
            object.__setattr__(self, "holder", self.limit)


@dataclass(frozen=True)
class FallbackResult:
    substitutions: tuple[Substitution, ...]
    #: the limits for which no function could make room (the others still apply)
    failed_limits: tuple[int, ...]

    @property
    def ok(self) -> bool:
        return not self.failed_limits

    @property
    def failed_limit(self) -> int | None:
        """The first limit that found no room, or None."""
        return self.failed_limits[0] if self.failed_limits else None


def first_acceptable(candidates: Sequence[int], accept: Callable[[int], bool]) -> int | None:
    """The first candidate that ``accept`` takes, or None."""
    for candidate in candidates:
        if accept(candidate):
            return candidate
    return None


def holder_of(limit: int, active: Collection[int], held_by: Sequence[int] | None) -> int:
    """The limit whose row and hold stand for ``limit`` when the limits
    ``active`` are engaged: its ``held_by`` position limit where that one is
    engaged too (the two share a slot), else itself."""
    partner = -1 if held_by is None else held_by[limit]
    return partner if partner >= 0 and partner in active else limit


def run_fallback(task_rows: Sequence[Row], limit_rows: Sequence[Row], limits: Sequence[int],
                 full_rank: Callable[[list[Row], int], bool] | None = None,
                 choose: Callable[[list[Row], Row, list[int]], int | None] | None = None,
                 held_by: Sequence[int] | None = None) -> FallbackResult:
    """The seven-step exception procedure for the exceeded ``limits``.

    ``task_rows`` holds the role's fTr rows in priority order (slot 0 is
    priority 1); ``limit_rows[i]`` is the row of ``limits[i]``, and ``limits``
    come in limit-priority order. Rows are opaque: NumPy arrays for a numeric
    test, SymPy rows for an exact one. Steps 4–6: substitute the limit's row
    for the lowest-priority remaining function's; if the rank condition
    fails, try the next-lowest. ``full_rank(rows, slot)`` tests one trial
    (it is told which row is the substituted one); or ``choose(rows, row,
    candidates)`` returns the first candidate slot that passes, testing them
    all at once (:func:`fmcc.schemes.function_modes.fallback.linalg.first_substitution`). A limit that finds
    no room is recorded and skipped, so the limits after it still apply (the
    run-time step does the same).

    ``held_by[i]`` (indexed by limit; -1: none) is the position limit on
    motor velocity limit i's joint (``LimitIR.held_by``). Where both are
    engaged they share one slot, found at the turn of the first of them in
    priority order, with the position limit's row and hold (its
    :attr:`Substitution.holder`): a joint held at its position bound has
    zero speed, so the velocity limit needs no function of its own
    (docs/design-choices.md, "A position and a velocity limit on one
    joint")."""
    if choose is None:
        def choose(rows, row, candidates):
            return first_acceptable(candidates, lambda slot: full_rank(rows[:slot] + [row] + rows[slot + 1:], slot))
    rows = list(task_rows)
    row_of = dict(zip(limits, limit_rows))
    displaced: set[int] = set()
    #: the slot each holder took
    placed: dict[int, int] = {}
    done: list[Substitution] = []
    failed: list[int] = []
    for limit in limits:
        holder = holder_of(limit, row_of, held_by)
        if holder in placed:
            done.append(Substitution(limit, placed[holder], holder))
            continue
        row = row_of[holder]
        candidates = [slot for slot in range(len(rows) - 1, -1, -1) if slot not in displaced]
        slot = choose(rows, row, candidates)
        if slot is None:
            failed.append(limit)
            continue
        rows[slot] = row
        displaced.add(slot)
        placed[holder] = slot
        done.append(Substitution(limit, slot, holder))
    return FallbackResult(tuple(done), tuple(failed))
