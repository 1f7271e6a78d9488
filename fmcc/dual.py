"""Forward-mode automatic differentiation over the spec's expression AST.

The reference evaluates the forward kinematics by walking the AST with
:class:`Dual` numbers, so its Jacobian aTv is exact and independent of the
CasADi derivation that feeds the generated C.
"""

from __future__ import annotations

import math

import numpy as np

from fmcc.spec import expr


class Dual:
    """A value and its gradient with respect to the seeded variables."""

    __slots__ = ("value", "grad")

    def __init__(self, value: float, grad: np.ndarray):
        self.value = float(value)
        self.grad = grad

    def _lift(self, other) -> "Dual":
        return other if isinstance(other, Dual) else Dual(other, np.zeros_like(self.grad))

    def __add__(self, other):
        other = self._lift(other)
        return Dual(self.value + other.value, self.grad + other.grad)

    __radd__ = __add__

    def __sub__(self, other):
        other = self._lift(other)
        return Dual(self.value - other.value, self.grad - other.grad)

    def __rsub__(self, other):
        return self._lift(other) - self

    def __mul__(self, other):
        other = self._lift(other)
        return Dual(self.value * other.value, self.grad * other.value + other.grad * self.value)

    __rmul__ = __mul__

    def __truediv__(self, other):
        other = self._lift(other)
        return Dual(self.value / other.value,
                    (self.grad * other.value - other.grad * self.value) / other.value ** 2)

    def __rtruediv__(self, other):
        return self._lift(other) / self

    def __neg__(self):
        return Dual(-self.value, -self.grad)

    def __pow__(self, other):
        other = self._lift(other)
        value = self.value ** other.value
        grad = other.value * self.value ** (other.value - 1) * self.grad if self.value != 0 or other.value >= 1 \
            else np.zeros_like(self.grad)
        if np.any(other.grad):
            grad = grad + value * math.log(self.value) * other.grad
        return Dual(value, grad)

    def __rpow__(self, other):
        return self._lift(other) ** self


def _chain(f, df):
    return lambda x: Dual(f(x.value), df(x.value) * x.grad)


def _atan2(y: Dual, x: Dual) -> Dual:
    r2 = x.value ** 2 + y.value ** 2
    return Dual(math.atan2(y.value, x.value), (x.value * y.grad - y.value * x.grad) / r2)


def _pick(condition: bool, a: Dual, b: Dual) -> Dual:
    return a if condition else b


DUAL_OPS = {
    "+": lambda a, b: a + b, "-": lambda a, b: a - b, "*": lambda a, b: a * b,
    "/": lambda a, b: a / b, "^": lambda a, b: a ** b, "neg": lambda a: -a,
    "sin": _chain(math.sin, math.cos),
    "cos": _chain(math.cos, lambda v: -math.sin(v)),
    "tan": _chain(math.tan, lambda v: 1 / math.cos(v) ** 2),
    "asin": _chain(math.asin, lambda v: 1 / math.sqrt(1 - v * v)),
    "acos": _chain(math.acos, lambda v: -1 / math.sqrt(1 - v * v)),
    "atan": _chain(math.atan, lambda v: 1 / (1 + v * v)),
    "sinh": _chain(math.sinh, math.cosh),
    "cosh": _chain(math.cosh, math.sinh),
    "tanh": _chain(math.tanh, lambda v: 1 - math.tanh(v) ** 2),
    "sqrt": _chain(math.sqrt, lambda v: 0.5 / math.sqrt(v)),
    "exp": _chain(math.exp, math.exp),
    "log": _chain(math.log, lambda v: 1 / v),
    "abs": _chain(abs, lambda v: math.copysign(1.0, v) if v else 0.0),
    "atan2": _atan2,
    "step": lambda x: Dual(1.0 if x.value >= 0 else 0.0, np.zeros_like(x.grad)),
    "min": lambda a, b: _pick(a.value <= b.value, a, b),
    "max": lambda a, b: _pick(a.value >= b.value, a, b),
}


def value_and_jacobian(nodes, names, point) -> tuple[np.ndarray, np.ndarray]:
    """Values of the ASTs at ``point`` and their Jacobian w.r.t. ``names``."""
    n = len(names)
    env = {name: Dual(point[i], np.eye(n)[i]) for i, name in enumerate(names)}
    number = lambda node: Dual(float(node.value), np.zeros(n))
    memo: dict = {}   # subtrees the ASTs share are evaluated once
    results = [expr.evaluate(node, env, DUAL_OPS, number, memo) for node in nodes]
    return (np.array([r.value for r in results]),
            np.array([r.grad for r in results]).reshape(len(nodes), n))
