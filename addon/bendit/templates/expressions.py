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
from collections.abc import Callable, Mapping
from typing import Any

FUNCTIONS: dict[str, Callable[..., float]] = {
    "sqrt": math.sqrt, "sin": math.sin, "cos": math.cos, "tan": math.tan,
    "asin": math.asin, "acos": math.acos, "atan": math.atan, "atan2": math.atan2,
    "abs": abs, "min": min, "max": max,
}
CONSTANTS: dict[str, float] = {"pi": math.pi}
MAX_LENGTH = 2000  # characters; a definition is data, not a program
MAX_DEPTH = 100  # nesting of operators and calls (1,500 unary minuses overflowed Python's stack)

_BINARY = (ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow)
_UNARY = (ast.USub, ast.UAdd)

Env = Mapping[str, float]


class ExpressionError(ValueError):
    """An expression that is not allowed, refers to an unknown name, or cannot be evaluated."""


class Expression:
    """A compiled expression: ``Expression("w + b/2")(env) -> float``.

    The source's syntax tree is checked node by node (``_checked``), its numbers made floats,
    and only then compiled to Python bytecode, evaluated without builtins: a tree of closures
    per node had cost the shape stages a tenth of their time in template vertices.
    """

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
        self.names: set[str] = set()
        try:
            tree = ast.parse(source.strip(), mode="eval")
            self.tree = self._checked(tree.body, 0)
            self._code = _bytecode(self.tree)
        except SyntaxError as exc:
            raise ExpressionError(f"cannot parse {source!r}: {exc.msg}") from None
        except (RecursionError, MemoryError):  # the parser's or the compiler's own limits
            raise ExpressionError(f"expression nested deeper than {MAX_DEPTH} levels") from None

    def __call__(self, env: Env) -> float:
        return _number(_run(self._code, env, self.source), self.source)

    def __repr__(self) -> str:
        return f"Expression({self.source!r})"

    def _checked(self, node: ast.AST, depth: int) -> ast.expr:
        """The node with its numbers as floats; ExpressionError at anything not allowed."""
        if depth > MAX_DEPTH:
            raise ExpressionError(f"expression nested deeper than {MAX_DEPTH} levels")
        depth += 1
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, int | float):
                raise ExpressionError(f"only numbers are allowed as constants, got {node.value!r}")
            return ast.Constant(float(node.value), **_AT)
        if isinstance(node, ast.Name):
            if node.id in FUNCTIONS:
                raise ExpressionError(f"function {node.id!r} used without a call")
            if node.id in CONSTANTS:
                return ast.Constant(CONSTANTS[node.id], **_AT)
            self.names.add(node.id)  # looked up in the environment only, never in globals
            key = ast.Constant(node.id, **_AT)
            return ast.Subscript(ast.Name(_ENV, ast.Load(), **_AT), key, ast.Load(), **_AT)
        if isinstance(node, ast.BinOp) and isinstance(node.op, _BINARY):
            return ast.BinOp(self._checked(node.left, depth), node.op, self._checked(node.right, depth), **_AT)
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, _UNARY):
            return ast.UnaryOp(node.op, self._checked(node.operand, depth), **_AT)
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name) or node.func.id not in FUNCTIONS:
                raise ExpressionError(f"only calls of {sorted(FUNCTIONS)} are allowed")
            if node.keywords:
                raise ExpressionError("keyword arguments are not allowed")
            args = [self._checked(a, depth) for a in node.args]
            return ast.Call(ast.Name(node.func.id, ast.Load(), **_AT), args, [], **_AT)
        raise ExpressionError(f"{type(node).__name__} is not allowed in a template expression")


class ExpressionTuple:
    """Several checked expressions evaluated at once (a template's vertex coordinates):
    ``ExpressionTuple([e1, e2])(env) -> (v1, v2)``, one bytecode call for all."""

    def __init__(self, expressions: list[Expression]):
        self.expressions = list(expressions)
        self._code = _bytecode(ast.Tuple([e.tree for e in self.expressions], ast.Load(), **_AT))
        self._source = ", ".join(e.source for e in self.expressions)

    def __call__(self, env: Env) -> tuple[float, ...]:
        values = _run(self._code, env, self._source)
        try:
            return tuple(map(float, values))
        except TypeError:  # a complex value: name its expression
            return tuple(_number(v, e.source) for v, e in zip(values, self.expressions, strict=True))


_GLOBALS = {"__builtins__": {}, **FUNCTIONS}
# Every node of a checked tree is new and placed at the start of line 1 (messages quote the
# source, not positions): ast.fix_missing_locations had taken 60 % of loading the templates.
_AT = {"lineno": 1, "col_offset": 0, "end_lineno": 1, "end_col_offset": 0}
_ENV = "_env"  # the environment in the bytecode: every name in an expression is a key into it


def _bytecode(tree: ast.expr) -> Any:
    return compile(ast.Expression(tree), "<template expression>", "eval")


def _run(code: Any, env: Env, source: str) -> Any:
    try:
        return eval(code, _GLOBALS, {_ENV: env})  # noqa: S307 - a checked tree, no builtins
    except KeyError as exc:
        raise ExpressionError(f"unknown name {exc.args[0]!r} in {source!r}") from None
    except (OverflowError, ZeroDivisionError, ValueError, TypeError) as exc:
        raise ExpressionError(f"cannot evaluate {source!r}: {exc}") from None


def _number(value: Any, source: str) -> float:
    if isinstance(value, complex):
        raise ExpressionError(f"{source!r} is complex (negative base to a fractional power)")
    return float(value)


def evaluate(source: str | int | float, env: Env) -> float:
    return Expression(source)(env)
