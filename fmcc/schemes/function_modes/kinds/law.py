"""A control law as one expression, which both evaluates and prints itself as C.

A kind's module writes its law once, in Python's own operators over the
signals and gains below (``K_p * (latched - x) - K_v * dx``); the operators
build a small tree instead of computing. The NumPy reference and the analysis
evaluate that tree (:meth:`Term.value`), the emitter prints it
(:meth:`Term.c`): the same operations on the same operands in the same order,
so that the reference and the generated C agree to the bit in double.

The printed C is fully determined by the tree: left-associative chains print
without parentheses (``a - b + c`` is ``(a - b) + c`` in both languages), a
right operand of equal precedence and a lower-precedence operand of ``*``
print inside parentheses, so that C groups the operations as the tree does —
floating-point addition is not associative, and the grouping is the law's.
Gains print as round-tripping literals (:func:`fmcc.codegen.cfloat.c_number`).

Only ``+``, binary and unary ``−`` and ``×`` exist: every law of Fig. 10 is
linear in its signals, and :meth:`Term.slope` relies on it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from fmcc.codegen.cfloat import c_number

#: C's precedence of the operators a law uses (higher binds tighter)
_ADDITIVE, _MULTIPLICATIVE, _UNARY, _PRIMARY = 1, 2, 3, 4


class Term:
    """A node of a law's expression; combine with ``+``, ``-``, ``*``."""

    precedence = _PRIMARY

    def value(self, gains: Mapping[str, float], signals: Mapping[str, Any]) -> Any:
        """The law's value: floats (or NumPy or CasADi scalars) combined with
        the operators of the tree, in its order."""
        raise NotImplementedError

    def c(self, gains: Mapping[str, float], signals: Mapping[str, str]) -> str:
        """The law as a C expression: gains as literals, each signal as the
        C text ``signals`` gives for it."""
        raise NotImplementedError

    def signals(self) -> frozenset[str]:
        """The names of the signals the law reads."""
        raise NotImplementedError

    def gains(self) -> frozenset[str]:
        """The names of the gains the law takes."""
        raise NotImplementedError

    def slope(self, signal: str, gains: Mapping[str, float]) -> float:
        """∂u/∂signal of the (linear) law: its coefficient of ``signal``,
        exact for these laws (products with 1 and 0, sums with 0)."""
        raise NotImplementedError

    def __add__(self, other: Term) -> Term:
        return Sum(self, other)

    def __sub__(self, other: Term) -> Term:
        return Difference(self, other)

    def __mul__(self, other: Term) -> Term:
        return Product(self, other)

    def __neg__(self) -> Term:
        return Negation(self)

    def _operand(self, operand: Term, gains, signals, tighter: bool) -> str:
        """``operand`` printed as an operand of this node, in parentheses
        where C would otherwise group it differently: when it binds more
        loosely, or (``tighter``, a right operand) equally."""
        text = operand.c(gains, signals)
        loose = operand.precedence < self.precedence or (tighter and operand.precedence == self.precedence)
        return f"({text})" if loose else text


@dataclass(frozen=True, eq=False)
class Signal(Term):
    """A signal of the mode, one of :data:`SIGNALS`."""
    name: str

    def value(self, gains, signals):
        return signals[self.name]

    def c(self, gains, signals):
        return signals[self.name]

    def signals(self):
        return frozenset({self.name})

    def gains(self):
        return frozenset()

    def slope(self, signal, gains):
        return 1.0 if signal == self.name else 0.0


@dataclass(frozen=True, eq=False)
class Gain(Term):
    """A gain of the function's controller (``K_p``, ``K_v``, ``K_f``): a
    constant of the generated C."""
    name: str

    def value(self, gains, signals):
        return gains[self.name]

    def c(self, gains, signals):
        return c_number(gains[self.name])

    def signals(self):
        return frozenset()

    def gains(self):
        return frozenset({self.name})

    def slope(self, signal, gains):
        return 0.0


@dataclass(frozen=True, eq=False)
class _Binary(Term):
    left: Term
    right: Term
    symbol = ""

    def c(self, gains, signals):
        return (f"{self._operand(self.left, gains, signals, tighter=False)} {self.symbol} "
                f"{self._operand(self.right, gains, signals, tighter=True)}")

    def signals(self):
        return self.left.signals() | self.right.signals()

    def gains(self):
        return self.left.gains() | self.right.gains()


class Sum(_Binary):
    precedence, symbol = _ADDITIVE, "+"

    def value(self, gains, signals):
        return self.left.value(gains, signals) + self.right.value(gains, signals)

    def slope(self, signal, gains):
        return self.left.slope(signal, gains) + self.right.slope(signal, gains)


class Difference(_Binary):
    precedence, symbol = _ADDITIVE, "-"

    def value(self, gains, signals):
        return self.left.value(gains, signals) - self.right.value(gains, signals)

    def slope(self, signal, gains):
        return self.left.slope(signal, gains) - self.right.slope(signal, gains)


class Product(_Binary):
    precedence, symbol = _MULTIPLICATIVE, "*"

    def value(self, gains, signals):
        return self.left.value(gains, signals) * self.right.value(gains, signals)

    def slope(self, signal, gains):
        # linear: at most one factor reads signals, the other is a gain product
        if self.left.signals() and self.right.signals():
            raise ValueError("a product of two signals: the law is not linear")
        if self.left.signals():
            return self.left.slope(signal, gains) * self.right.value(gains, {})
        return self.left.value(gains, {}) * self.right.slope(signal, gains)


@dataclass(frozen=True, eq=False)
class Negation(Term):
    operand: Term
    precedence = _UNARY

    def value(self, gains, signals):
        return -self.operand.value(gains, signals)

    def c(self, gains, signals):
        # a gain may print as a negative literal: "--1.5" would be C's decrement
        text = self.operand.c(gains, signals)
        return f"-{text}" if isinstance(self.operand, Signal) else f"-({text})"

    def signals(self):
        return self.operand.signals()

    def gains(self):
        return self.operand.gains()

    def slope(self, signal, gains):
        return -self.operand.slope(signal, gains)


# The signals of a function (Fig. 10): its mode's position x = fTa x_a and
# velocity ẋ = fTr q̇_r, the environment's force on the mode f = fTa f_a (eq. 4),
# the caller's reference, and the mode's position when its role started.
x, dx, force, ref, latched = (Signal(name) for name in ("x", "dx", "force", "ref", "latched"))
#: every signal a law may read, in the order of ``function_commands``'s arguments
SIGNALS = ("x", "dx", "force", "ref", "latched")
#: the gains of the laws
K_p, K_v, K_f = Gain("K_p"), Gain("K_v"), Gain("K_f")
