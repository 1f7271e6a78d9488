"""The expression language of specs: a whitelisted parser and its backends.

Spec strings such as ``"x_A - x_B"`` or ``"l1*cos(q1) + l2*cos(q1 + q2)"`` are
parsed here by a small recursive-descent parser into an immutable AST. Nothing
is ever passed to ``eval`` or ``sympify``. Grammar (``^`` binds tightest and is
right-associative; unary minus binds looser than ``^``, so ``-x^2 = -(x^2)``)::

    expr   := term (("+" | "-") term)*
    term   := unary (("*" | "/") unary)*
    unary  := ("+" | "-") unary | power
    power  := atom ("^" unary)?
    atom   := NUMBER | NAME | NAME "(" expr ("," expr)* ")" | "(" expr ")"

``step(x)`` is 1 for x ≥ 0 and 0 below (for scenarios in time).
Names must be declared by the spec (the caller passes the allowed set);
functions and constants come from :data:`FUNCTIONS` and :data:`CONSTANTS`.
An AST is turned into CasADi SX (:func:`to_casadi`), exact SymPy
(:func:`to_sympy`, numbers kept as rationals from their decimal text), or
evaluated over any number-like type (:func:`evaluate`), which the NumPy
reference uses with dual numbers for exact derivatives.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from fractions import Fraction
from typing import Callable, Mapping

from fmcc.errors import SpecError, SpecPath, did_you_mean, excerpt, shorten

#: function name -> number of arguments
FUNCTIONS: dict[str, int] = {
    "sin": 1, "cos": 1, "tan": 1, "asin": 1, "acos": 1, "atan": 1, "atan2": 2,
    "sinh": 1, "cosh": 1, "tanh": 1, "sqrt": 1, "exp": 1, "log": 1, "abs": 1,
    "min": 2, "max": 2, "step": 1,
}
CONSTANTS: dict[str, float] = {"pi": math.pi}

MAX_LENGTH = 2000
MAX_DEPTH = 50


@dataclass(frozen=True)
class Number:
    text: str

    @property
    def value(self) -> Fraction:
        return Fraction(self.text)


@dataclass(frozen=True)
class Name:
    name: str


@dataclass(frozen=True)
class Unary:
    op: str
    operand: "Node"


@dataclass(frozen=True)
class Binary:
    op: str
    left: "Node"
    right: "Node"


@dataclass(frozen=True)
class Call:
    function: str
    args: tuple["Node", ...]


Node = Number | Name | Unary | Binary | Call

_TOKEN = re.compile(r"""
    (?P<space>\s+)
  | (?P<number>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)
  | (?P<name>[A-Za-z_][A-Za-z_0-9]*)
  | (?P<op>[-+*/^(),])
""", re.VERBOSE)


@dataclass(frozen=True)
class _Token:
    kind: str
    text: str
    column: int


def _tokenize(text: str, path: SpecPath) -> list[_Token]:
    tokens, pos = [], 0
    while pos < len(text):
        match = _TOKEN.match(text, pos)
        if match is None:
            raise SpecError(path, f"unexpected character {text[pos]!r} in expression "
                            f"{excerpt(text, pos)!r} (allowed: numbers, declared names, + - * / ^ "
                            "parentheses and the functions " + ", ".join(FUNCTIONS) + ")",
                            column_offset=pos)
        if match.lastgroup != "space":
            tokens.append(_Token(match.lastgroup, match.group(), pos))
        pos = match.end()
    tokens.append(_Token("end", "", len(text)))
    return tokens


class _Parser:
    def __init__(self, text: str, names: frozenset[str], path: SpecPath):
        self.text, self.names, self.path = text, names, path
        self.tokens = _tokenize(text, path)
        self.pos = 0
        self.depth = 0

    def error(self, token: _Token, message: str) -> SpecError:
        return SpecError(self.path, f"{message} in expression {excerpt(self.text, token.column)!r}",
                         column_offset=token.column)

    def peek(self) -> _Token:
        return self.tokens[self.pos]

    def take(self) -> _Token:
        token = self.tokens[self.pos]
        self.pos += 1
        return token

    def expect(self, text: str) -> None:
        token = self.take()
        if token.text != text:
            found = repr(shorten(token.text)) if token.text else "the end"
            raise self.error(token, f"expected {text!r} but found {found}")

    def nested(self, token: _Token):
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise self.error(token, f"nesting deeper than {MAX_DEPTH} levels")

    def parse(self) -> Node:
        node = self.expr()
        token = self.peek()
        if token.kind != "end":
            raise self.error(token, f"unexpected {shorten(token.text)!r}")
        return node

    def expr(self) -> Node:
        node = self.term()
        while self.peek().text in ("+", "-"):
            op = self.take().text
            node = Binary(op, node, self.term())
        return node

    def term(self) -> Node:
        node = self.unary()
        while self.peek().text in ("*", "/"):
            token = self.take()
            after = self.peek()
            if token.text == "*" and after.text == "*" and after.column == token.column + 1:
                raise self.error(token, "'**' is not an operator here: the power is '^' "
                                 "(write x^2 for x squared)")
            node = Binary(token.text, node, self.unary())
        return node

    def unary(self) -> Node:
        token = self.peek()
        if token.text in ("+", "-"):
            self.take()
            self.nested(token)
            operand = self.unary()
            self.depth -= 1
            return operand if token.text == "+" else Unary("-", operand)
        return self.power()

    def power(self) -> Node:
        base = self.atom()
        if self.peek().text == "^":
            token = self.take()
            self.nested(token)
            exponent = self.unary()
            self.depth -= 1
            return Binary("^", base, exponent)
        return base

    def atom(self) -> Node:
        token = self.take()
        if token.kind == "number":
            return Number(token.text)
        if token.kind == "name":
            if self.peek().text == "(":
                return self.call(token)
            if token.text in self.names:
                return Name(token.text)
            if token.text in CONSTANTS:
                return Number(repr(CONSTANTS[token.text]))
            if token.text in FUNCTIONS:
                raise self.error(token, f"function '{token.text}' needs arguments")
            raise self.error(token, f"unknown name '{shorten(token.text)}'" + did_you_mean(token.text, self.names))
        if token.text == "(":
            self.nested(token)
            node = self.expr()
            self.depth -= 1
            self.expect(")")
            return node
        found = repr(shorten(token.text)) if token.text else "the end"
        raise self.error(token, f"expected a number, a name or '(' but found {found}")

    def call(self, token: _Token) -> Node:
        if token.text not in FUNCTIONS:
            raise self.error(token, f"'{shorten(token.text)}' is not an allowed function "
                             "(allowed: " + ", ".join(FUNCTIONS) + ")")
        self.take()  # "("
        self.nested(token)
        args = [self.expr()]
        while self.peek().text == ",":
            self.take()
            args.append(self.expr())
        self.depth -= 1
        self.expect(")")
        if len(args) != FUNCTIONS[token.text]:
            raise self.error(token, f"'{token.text}' takes {FUNCTIONS[token.text]} "
                             f"argument(s), got {len(args)}")
        return Call(token.text, tuple(args))


def too_long(text: str) -> str:
    """The message for an expression past :data:`MAX_LENGTH` (the spec's
    models refuse it with the same words)."""
    return f"an expression may have at most {MAX_LENGTH} characters; this one has {len(text)}"


def parse(text: object, names: frozenset[str] | set[str], path: SpecPath) -> Node:
    """Parse a spec expression; numbers may be given as YAML numbers."""
    if isinstance(text, bool) or not isinstance(text, (str, int, float)):
        raise SpecError(path, "expected an expression (a string or a number)")
    if isinstance(text, (int, float)):
        if not math.isfinite(text):
            raise SpecError(path, "numbers must be finite")
        return Number(repr(text) if isinstance(text, float) else str(text))
    if len(text) > MAX_LENGTH:
        raise SpecError(path, too_long(text))
    if not text.strip():
        raise SpecError(path, "empty expression")
    node = _Parser(text, frozenset(names), path).parse()
    check_constants(node, path)
    return node


def reserved_name(name: str) -> str | None:
    """Why a spec may not declare ``name`` for use in expressions (it would
    shadow a built-in constant or function), or None."""
    if name in CONSTANTS:
        return f"'{name}' is the built-in constant {name} = {CONSTANTS[name]!r} of expressions"
    if name in FUNCTIONS:
        return f"'{name}' is a built-in function of expressions"
    return None


_FLOAT_FUNCTIONS: dict[str, Callable] = {
    "sin": math.sin, "cos": math.cos, "tan": math.tan, "asin": math.asin, "acos": math.acos,
    "atan": math.atan, "atan2": math.atan2, "sinh": math.sinh, "cosh": math.cosh,
    "tanh": math.tanh, "sqrt": math.sqrt, "exp": math.exp, "log": math.log, "abs": abs,
    "min": min, "max": max, "step": lambda x: 1.0 if x >= 0 else 0.0,
}


def _fold(node: Node, path: SpecPath, memo: dict | None = None) -> float | None:
    """The float value of ``node`` if it holds no name (else None); a
    constant part that is not a finite double is a :class:`SpecError`.
    A shared subtree is folded once (``memo``, as in :func:`evaluate`)."""
    memo = {} if memo is None else memo
    if id(node) in memo:
        return memo[id(node)][1]
    value = _fold_once(node, path, memo)
    memo[id(node)] = (node, value)
    return value


def _fold_once(node: Node, path: SpecPath, memo: dict) -> float | None:
    if isinstance(node, Name):
        return None
    if isinstance(node, Number):
        parts = [None]
    elif isinstance(node, Unary):
        parts = [_fold(node.operand, path, memo)]
    elif isinstance(node, Binary):
        parts = [_fold(node.left, path, memo), _fold(node.right, path, memo)]
    else:
        parts = [_fold(a, path, memo) for a in node.args]
    if not isinstance(node, Number) and any(p is None for p in parts):
        return None
    try:
        if isinstance(node, Number):
            value = float(node.value)
        elif isinstance(node, Unary):
            value = -parts[0]
        elif isinstance(node, Binary) and node.op == "^":
            value = math.pow(*parts)
        elif isinstance(node, Binary):
            value = _ARITHMETIC[node.op](*parts)
        else:
            value = float(_FLOAT_FUNCTIONS[node.function](*parts))
    except OverflowError:
        value = math.inf
    except (ValueError, ZeroDivisionError):
        value = math.nan
    if not math.isfinite(value):
        why = "overflows a double" if value in (math.inf, -math.inf) else "is undefined"
        raise SpecError(path, f"the constant {shorten(render(node))} {why}: every constant part of an "
                        "expression must be a finite number")
    return value


def check_constants(node: Node, path: SpecPath) -> None:
    """Refuse an expression whose constant parts (literals, inlined constants
    and what they combine into, such as ``1e308*10`` or ``k^2``) are not
    finite doubles, which C cannot be given."""
    _fold(node, path)


def inline(node: Node, mapping: Mapping[str, Node], path: SpecPath) -> Node:
    """:func:`substitute`, then :func:`check_constants` on the result."""
    node = substitute(node, mapping)
    check_constants(node, path)
    return node


_PRECEDENCE = {"+": 1, "-": 1, "*": 2, "/": 2, "neg": 3, "^": 4}


def render(node: Node) -> str:
    """The text of an AST, with only the parentheses it needs."""
    def text(n: Node, outer: int) -> str:
        if isinstance(n, Number):
            return n.text
        if isinstance(n, Name):
            return n.name
        if isinstance(n, Call):
            return f"{n.function}({', '.join(text(a, 0) for a in n.args)})"
        if isinstance(n, Unary):
            inner, body = _PRECEDENCE["neg"], "-" + text(n.operand, _PRECEDENCE["neg"])
        else:
            inner = _PRECEDENCE[n.op]
            right = inner if n.op == "^" else inner + 1
            left = inner + 1 if n.op == "^" else inner
            body = f"{text(n.left, left)}{n.op if n.op in '*/^' else f' {n.op} '}{text(n.right, right)}"
        return f"({body})" if inner < outer else body
    return text(node, 0)


def names_in(node: Node) -> set[str]:
    """The declared names an expression refers to (a shared subtree is visited once)."""
    found: set[str] = set()
    seen: dict[int, Node] = {}

    def walk(n: Node) -> None:
        if id(n) in seen:
            return
        seen[id(n)] = n
        if isinstance(n, Name):
            found.add(n.name)
        elif isinstance(n, Unary):
            walk(n.operand)
        elif isinstance(n, Binary):
            walk(n.left)
            walk(n.right)
        elif isinstance(n, Call):
            for a in n.args:
                walk(a)
    walk(node)
    return found


def evaluate(node: Node, env: Mapping[str, object], ops: Mapping[str, Callable],
             number: Callable[[Number], object], memo: dict | None = None) -> object:
    """Fold an AST with a backend: ``ops`` maps operators and function names
    to callables, ``number`` turns a literal into the backend's number type.

    A subtree shared by several parents (the forward kinematics of a URDF
    chain is a DAG, :mod:`fmcc.robots.kinematics`) is folded once: ``memo``
    maps ``id(node)`` to its value; pass one dict to several calls over the
    same ASTs to share it between them."""
    memo = {} if memo is None else memo

    def fold(n: Node):
        key = id(n)
        if key in memo:
            return memo[key][1]
        if isinstance(n, Number):
            value = number(n)
        elif isinstance(n, Name):
            value = env[n.name]
        elif isinstance(n, Unary):
            value = ops["neg"](fold(n.operand))
        elif isinstance(n, Binary):
            value = ops[n.op](fold(n.left), fold(n.right))
        else:
            value = ops[n.function](*(fold(a) for a in n.args))
        # the node is kept beside its value so that its id stays its own
        memo[key] = (n, value)
        return value
    return fold(node)


_ARITHMETIC: dict[str, Callable] = {
    "+": lambda a, b: a + b, "-": lambda a, b: a - b, "*": lambda a, b: a * b,
    "/": lambda a, b: a / b, "^": lambda a, b: a ** b, "neg": lambda a: -a,
}


def casadi_ops():
    import casadi as ca
    table = dict(_ARITHMETIC)
    table.update({name: getattr(ca, name) for name in
                  ("sin", "cos", "tan", "asin", "acos", "atan", "atan2",
                   "sinh", "cosh", "tanh", "sqrt", "exp", "log")})
    table.update({"abs": ca.fabs, "min": ca.fmin, "max": ca.fmax,
                  "step": lambda x: ca.if_else(x >= 0, 1, 0)})
    return table


def sympy_ops():
    import sympy as sp
    table = dict(_ARITHMETIC)
    table.update({name: getattr(sp, name) for name in
                  ("sin", "cos", "tan", "asin", "acos", "atan", "atan2",
                   "sinh", "cosh", "tanh", "sqrt", "exp", "log")})
    table.update({"abs": sp.Abs, "min": sp.Min, "max": sp.Max,
                  "step": lambda x: sp.Heaviside(x, 1)})
    return table


def to_casadi(node: Node, env: Mapping[str, object], memo: dict | None = None):
    """CasADi SX of an AST; ``env`` maps names to SX symbols or expressions
    (``memo``: share the conversion of common subtrees, :func:`evaluate`)."""
    import casadi as ca
    return evaluate(node, env, casadi_ops(), lambda n: ca.SX(float(n.value)), memo)


def to_sympy(node: Node, env: Mapping[str, object], memo: dict | None = None):
    """Exact SymPy of an AST (literals become rationals of their decimal text)."""
    import sympy as sp
    return evaluate(node, env, sympy_ops(),
                    lambda n: sp.Rational(n.value.numerator, n.value.denominator), memo)


def substitute(node: Node, mapping: Mapping[str, Node]) -> Node:
    """Replace names by ASTs (renaming a template's local names, inlining
    constants). A shared subtree is rewritten once and stays shared."""
    memo: dict[int, tuple[Node, Node]] = {}

    def walk(n: Node) -> Node:
        key = id(n)
        if key in memo:
            return memo[key][1]
        if isinstance(n, Name):
            out = mapping.get(n.name, n)
        elif isinstance(n, Unary):
            out = Unary(n.op, walk(n.operand))
        elif isinstance(n, Binary):
            out = Binary(n.op, walk(n.left), walk(n.right))
        elif isinstance(n, Call):
            out = Call(n.function, tuple(walk(a) for a in n.args))
        else:
            out = n
        memo[key] = (n, out)
        return out
    return walk(node)


def constant(value: float) -> Number:
    """A literal for a constant value (round-trips exactly)."""
    return Number(repr(float(value)))
