"""One safe expression language for scale factors, in study specs and on the command line.

An expression is arithmetic in floats over

* numbers (``2``, ``0.5``, ``-3e2``), the constants ``pi`` and ``e``;
* names of declared inputs (``W``, ``Wref``; a declared input named ``pi`` or ``e`` shadows the
  constant);
* binary ``+ - * / **`` (``**`` right-associative, as in Python), unary ``+ -``, parentheses;
* the functions ``sqrt``, ``exp``, ``log`` (natural), ``sin``, ``cos`` [rad], one argument each.

Anything else (calls of other names, attributes, subscripts, comparisons, lambdas, strings, ...)
is refused by :func:`parse_expression` with a message naming what was found and what is allowed.
The text is parsed by :func:`ast.parse` and evaluated by walking the tree; nothing is passed to
:func:`eval`.

Where it is used: a matrix term's ``scale = "(W / Wref)**2"`` in a study spec (parsed once at
load, its names checked against the declared parameters, evaluated per realisation by
:func:`evaluate_expression`) and a ``FILE:SCALE`` term of ``uqbrake cea``, where a scale has no
names (:func:`constant_value`): ``BWLL00.mat:(2*pi)**2``.

Examples
--------
>>> constant_value("(2*pi)**2") == (2 * 3.141592653589793) ** 2
True
>>> evaluate_expression(parse_expression("sqrt(W / Wref)"), {"W": 9.0, "Wref": 1.0})
3.0
"""

from __future__ import annotations

import ast
import math
from types import MappingProxyType
from typing import Mapping

__all__ = ["parse_expression", "expression_names", "evaluate_expression", "constant_value", "FUNCTIONS",
           "CONSTANTS", "MAX_LENGTH"]

#: Functions an expression may call, one argument each.
FUNCTIONS = MappingProxyType({"sqrt": math.sqrt, "exp": math.exp, "log": math.log, "sin": math.sin, "cos": math.cos})

#: Named constants (a declared input of the same name takes precedence).
CONSTANTS = MappingProxyType({"pi": math.pi, "e": math.e})

#: Longest expression text accepted [characters].
MAX_LENGTH = 1000

_BINOPS = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}
_UNARY = {ast.USub: lambda a: -a, ast.UAdd: lambda a: a}
_OPERATOR_SYMBOLS = {ast.FloorDiv: "//", ast.Mod: "%", ast.MatMult: "@", ast.LShift: "<<", ast.RShift: ">>",
                     ast.BitOr: "|", ast.BitXor: "^", ast.BitAnd: "&", ast.Invert: "~", ast.Not: "not"}


def _allowed(with_names: bool) -> str:
    names = "names of declared inputs, " if with_names else ""
    return (f"numbers, the constants pi and e, {names}+ - * / **, unary + and -, parentheses, and the "
            f"functions {', '.join(FUNCTIONS)} of one argument")


class _Refused(ValueError):
    """A construct outside the language (internal: parse_expression adds the text and the rules)."""


def _refuse(node: ast.AST, why: str = "") -> _Refused:
    try:
        shown = ast.unparse(node)
    except Exception:  # pragma: no cover - unparse handles every node ast.parse makes
        shown = type(node).__name__
    if len(shown) > 40:
        shown = shown[:37] + "..."
    return _Refused(f"{shown!r} ({type(node).__name__}{': ' + why if why else ''})")


def _check(node: ast.AST) -> None:
    if isinstance(node, ast.Expression):
        _check(node.body)
    elif isinstance(node, ast.Constant):
        if type(node.value) not in (int, float):  # bool, complex, str, bytes, None, Ellipsis
            raise _refuse(node, f"a {type(node.value).__name__} constant, not a real number")
    elif isinstance(node, ast.Name):
        pass  # checked against the declared names by the caller
    elif isinstance(node, ast.BinOp):
        if type(node.op) not in _BINOPS:
            raise _refuse(node, f"the operator {_OPERATOR_SYMBOLS.get(type(node.op), type(node.op).__name__)}")
        _check(node.left)
        _check(node.right)
    elif isinstance(node, ast.UnaryOp):
        if type(node.op) not in _UNARY:
            raise _refuse(node, f"the operator {_OPERATOR_SYMBOLS.get(type(node.op), type(node.op).__name__)}")
        _check(node.operand)
    elif isinstance(node, ast.Call):
        if not isinstance(node.func, ast.Name) or node.func.id not in FUNCTIONS:
            raise _refuse(node, f"a call of something other than {', '.join(FUNCTIONS)}")
        if len(node.args) != 1 or node.keywords:
            n = len(node.args) + len(node.keywords)
            raise _refuse(node, f"{node.func.id} with {n} arguments; it takes exactly one, not by keyword")
        _check(node.args[0])
    else:
        raise _refuse(node)


def parse_expression(text: str) -> ast.Expression:
    """Parse and check an expression (module docstring); the tree for :func:`evaluate_expression`.

    Raises
    ------
    ValueError
        Not a non-empty string of at most :data:`MAX_LENGTH` characters, not valid syntax, or a
        construct outside the language; the message shows the text, the construct found and what
        is allowed.
    """
    if not isinstance(text, str) or not text.strip():
        raise ValueError(f"expression must be a non-empty string, got {text!r}")
    if len(text) > MAX_LENGTH:
        raise ValueError(f"expression of {len(text)} characters; expected at most {MAX_LENGTH}")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ValueError(f"expression {text!r} is not valid arithmetic: {exc.msg}; allowed: {_allowed(True)}") from None
    except (RecursionError, MemoryError):
        raise ValueError(f"expression {text!r} is nested too deeply") from None
    try:
        _check(tree)
    except _Refused as exc:
        raise ValueError(f"expression {text!r} uses {exc}, which is not allowed; allowed: {_allowed(True)}") from None
    except RecursionError:
        raise ValueError(f"expression {text!r} is nested too deeply") from None
    return tree


def expression_names(tree: ast.Expression) -> set[str]:
    """Names an expression reads (function names excluded; ``pi`` and ``e`` included when used)."""
    funcs = {id(n.func) for n in ast.walk(tree) if isinstance(n, ast.Call)}
    return {n.id for n in ast.walk(tree) if isinstance(n, ast.Name) and id(n) not in funcs}


def evaluate_expression(tree: ast.Expression | str, values: Mapping[str, float]) -> float:
    """Value of a parsed (or textual) expression for the inputs ``values``, in floats.

    A name is looked up in ``values``, then in :data:`CONSTANTS`.

    Raises
    ------
    KeyError
        A name that is neither in ``values`` nor a constant.
    ValueError
        Division by zero, overflow, a function outside its domain (``sqrt(-1)``, ``log(0)``), a
        complex power (``(-1)**0.5``) or a non-finite result.
    """
    if isinstance(tree, str):
        tree = parse_expression(tree)

    def ev(node):
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant):
            return float(node.value)  # floats only: 10**10**10 overflows at once instead of hanging
        if isinstance(node, ast.Name):
            if node.id in values:
                return float(values[node.id])
            if node.id in CONSTANTS:
                return CONSTANTS[node.id]
            raise KeyError(f"expression refers to {node.id!r}, which is not among {sorted(values)} "
                           f"or the constants {sorted(CONSTANTS)}")
        if isinstance(node, ast.BinOp):
            out = _BINOPS[type(node.op)](ev(node.left), ev(node.right))
            if isinstance(out, complex):
                raise ValueError(f"{ast.unparse(node)!r} is complex ({out!r})")
            return out
        if isinstance(node, ast.UnaryOp):
            return _UNARY[type(node.op)](ev(node.operand))
        if isinstance(node, ast.Call):
            return FUNCTIONS[node.func.id](ev(node.args[0]))
        raise ValueError(f"unsupported expression node {type(node).__name__}")  # pragma: no cover

    try:
        value = float(ev(tree))
    except (ZeroDivisionError, OverflowError, ValueError) as exc:
        raise ValueError(f"expression {ast.unparse(tree)!r} cannot be evaluated for {dict(values)} ({exc})") from None
    if not math.isfinite(value):
        raise ValueError(f"expression {ast.unparse(tree)!r} evaluates to {value!r} for {dict(values)}; "
                         f"expected a finite number")
    return value


def constant_value(text: str) -> float:
    """Value of an expression without input names (a command-line scale such as ``(2*pi)**2``).

    Raises
    ------
    ValueError
        Anything :func:`parse_expression` refuses, a name other than ``pi`` and ``e``, or a value
        :func:`evaluate_expression` cannot give.
    """
    tree = parse_expression(text)
    names = sorted(expression_names(tree) - set(CONSTANTS))
    if names:
        raise ValueError(f"expression {text!r} uses the name(s) {names}; a constant expression takes no "
                         f"input names; allowed: {_allowed(False)}")
    return evaluate_expression(tree, {})
