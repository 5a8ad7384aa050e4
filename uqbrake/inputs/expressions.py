"""Safe arithmetic expressions over parameter names, for parameter-dependent matrix scale factors.

``scale = "Wref / W"`` in a study spec is parsed once (:func:`parse_expression`), its names are
checked against the declared parameters, and it is evaluated per realisation
(:func:`evaluate_expression`). Only numbers, names, ``+ - * / **``, unary signs and the functions
``sqrt``, ``exp``, ``log`` are allowed; nothing is passed to :func:`eval`.
"""

from __future__ import annotations

import ast
import math
from typing import Mapping

__all__ = ["parse_expression", "expression_names", "evaluate_expression", "FUNCTIONS"]

#: Functions an expression may call (one argument each).
FUNCTIONS = {"sqrt": math.sqrt, "exp": math.exp, "log": math.log}

_BINOPS = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}
_UNARY = {ast.USub: lambda a: -a, ast.UAdd: lambda a: a}


def parse_expression(text: str) -> ast.Expression:
    """Parse and check ``text``; raises ``ValueError`` naming the offending construct."""
    if not isinstance(text, str) or not text.strip():
        raise ValueError(f"expression must be a non-empty string, got {text!r}")
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError as exc:
        raise ValueError(f"expression {text!r} is not valid arithmetic: {exc.msg}") from None
    for node in ast.walk(tree):
        ok = isinstance(node, (ast.Expression, ast.BinOp, ast.UnaryOp, ast.Name, ast.Load, ast.Call))
        ok = ok or type(node) in _BINOPS or type(node) in _UNARY
        ok = ok or (isinstance(node, ast.Constant) and type(node.value) in (int, float))
        if isinstance(node, ast.Call):
            ok = (
                isinstance(node.func, ast.Name)
                and node.func.id in FUNCTIONS
                and len(node.args) == 1
                and not node.keywords
            )
        if not ok:
            raise ValueError(
                f"expression {text!r} uses {type(node).__name__}; allowed: numbers, parameter names, "
                f"+ - * / **, and {sorted(FUNCTIONS)} with one argument"
            )
    return tree


def expression_names(tree: ast.Expression) -> set[str]:
    """Parameter names an expression refers to (function names excluded)."""
    funcs = {id(n.func) for n in ast.walk(tree) if isinstance(n, ast.Call)}
    return {n.id for n in ast.walk(tree) if isinstance(n, ast.Name) and id(n) not in funcs}


def evaluate_expression(tree: ast.Expression | str, values: Mapping[str, float]) -> float:
    """Value of a parsed (or textual) expression for parameter ``values``."""
    if isinstance(tree, str):
        tree = parse_expression(tree)

    def ev(node):
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant):
            return float(node.value)
        if isinstance(node, ast.Name):
            if node.id not in values:
                raise KeyError(f"expression refers to {node.id!r}, which is not among {sorted(values)}")
            return float(values[node.id])
        if isinstance(node, ast.BinOp):
            return _BINOPS[type(node.op)](ev(node.left), ev(node.right))
        if isinstance(node, ast.UnaryOp):
            return _UNARY[type(node.op)](ev(node.operand))
        if isinstance(node, ast.Call):
            return FUNCTIONS[node.func.id](ev(node.args[0]))
        raise ValueError(f"unsupported expression node {type(node).__name__}")  # pragma: no cover

    return float(ev(tree))
