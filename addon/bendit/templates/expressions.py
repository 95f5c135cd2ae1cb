"""A small, safe evaluator for the arithmetic in template definitions.

Expressions are parsed with :mod:`ast` and only these forms are accepted: numbers, names of
the evaluation environment (parameters, ``l``, machine symbols, ``pi``), the binary operators
``+ - * / **``, unary ``+``/``-``, parentheses, and calls of the functions in ``FUNCTIONS``
with positional arguments. Anything else (attributes, subscripts, comprehensions, keywords,
lambdas, strings, ...) is rejected with :class:`ExpressionError` at compile time, so a user
template file can never run code. All arithmetic is in floats, so ``**`` cannot build huge
integers; overflow and domain errors surface as ExpressionError at evaluation time.
"""

from __future__ import annotations

import ast
import math
import operator
from collections.abc import Callable, Mapping

FUNCTIONS: dict[str, Callable[..., float]] = {
    "sqrt": math.sqrt, "sin": math.sin, "cos": math.cos, "tan": math.tan,
    "asin": math.asin, "acos": math.acos, "atan": math.atan, "atan2": math.atan2,
    "abs": abs, "min": min, "max": max,
}
CONSTANTS: dict[str, float] = {"pi": math.pi}
MAX_LENGTH = 2000  # characters; a definition is data, not a program

_BINARY = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: operator.truediv, ast.Pow: operator.pow}
_UNARY = {ast.USub: operator.neg, ast.UAdd: operator.pos}

Env = Mapping[str, float]


class ExpressionError(ValueError):
    """An expression that is not allowed, refers to an unknown name, or cannot be evaluated."""


class Expression:
    """A compiled expression: ``Expression("w + b/2")(env) -> float``."""

    def __init__(self, source: str | int | float):
        if isinstance(source, bool):
            raise ExpressionError(f"expression must be a string or number, got {source!r}")
        if isinstance(source, int | float):
            source = repr(float(source))
        if not isinstance(source, str):
            raise ExpressionError(f"expression must be a string or number, got {type(source).__name__}")
        if len(source) > MAX_LENGTH:
            raise ExpressionError(f"expression longer than {MAX_LENGTH} characters")
        self.source = source
        try:
            tree = ast.parse(source.strip(), mode="eval")
        except SyntaxError as exc:
            raise ExpressionError(f"cannot parse {source!r}: {exc.msg}") from None
        self.names: set[str] = set()
        self._fn = self._compile(tree.body)

    def __call__(self, env: Env) -> float:
        try:
            value = self._fn(env)
        except (OverflowError, ZeroDivisionError, ValueError, TypeError) as exc:
            raise ExpressionError(f"cannot evaluate {self.source!r}: {exc}") from None
        if isinstance(value, complex):
            raise ExpressionError(f"{self.source!r} is complex (negative base to a fractional power)")
        return float(value)

    def __repr__(self) -> str:
        return f"Expression({self.source!r})"

    def _compile(self, node: ast.AST) -> Callable[[Env], float]:
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, int | float):
                raise ExpressionError(f"only numbers are allowed as constants, got {node.value!r}")
            value = float(node.value)
            return lambda env: value
        if isinstance(node, ast.Name):
            name = node.id
            if name in CONSTANTS:
                value = CONSTANTS[name]
                return lambda env: value
            if name in FUNCTIONS:
                raise ExpressionError(f"function {name!r} used without a call")
            self.names.add(name)

            def lookup(env: Env) -> float:
                try:
                    return env[name]
                except KeyError:
                    raise ExpressionError(f"unknown name {name!r} in {self.source!r}") from None
            return lookup
        if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            op, left, right = _BINARY[type(node.op)], self._compile(node.left), self._compile(node.right)
            return lambda env: op(left(env), right(env))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
            op, operand = _UNARY[type(node.op)], self._compile(node.operand)
            return lambda env: op(operand(env))
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name) or node.func.id not in FUNCTIONS:
                raise ExpressionError(f"only calls of {sorted(FUNCTIONS)} are allowed")
            if node.keywords:
                raise ExpressionError("keyword arguments are not allowed")
            fn = FUNCTIONS[node.func.id]
            args = [self._compile(a) for a in node.args]
            return lambda env: fn(*(a(env) for a in args))
        raise ExpressionError(f"{type(node).__name__} is not allowed in a template expression")


def evaluate(source: str | int | float, env: Env) -> float:
    return Expression(source)(env)
