"""OpenSCENARIO parameters: ``${…}`` expressions, ``--param`` overrides, declared types.

An expression is evaluated on a small safe grammar (Python's ``ast``, nothing executed);
a parameter's value is parsed as its declared type and checked against its
``ConstraintGroup``s (one group must hold, every constraint of it), and a bad one is
refused naming the parameter.
"""

from __future__ import annotations

import ast
import math
import operator
import re
from collections.abc import Mapping
from typing import Any

from bas_acc.errors import ConfigError

__all__ = ["evaluate", "parse_params", "typed", "constraint_groups", "describe_constraints",
           "RULES"]  # fmt: skip

RULES = {
    "greaterThan": operator.gt, "lessThan": operator.lt, "equalTo": operator.eq,
    "greaterOrEqual": operator.ge, "lessOrEqual": operator.le, "notEqualTo": operator.ne,
}  # fmt: skip
_PARAM = re.compile(r"\$([A-Za-z_][A-Za-z0-9_]*)")
_FUNCS = {"round": round, "floor": math.floor, "ceil": math.ceil, "sqrt": math.sqrt,
          "pow": math.pow, "abs": abs}  # fmt: skip
_BINOPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: operator.truediv, ast.Mod: operator.mod, ast.Pow: operator.pow}  # fmt: skip
_CMPOPS = {ast.Eq: operator.eq, ast.NotEq: operator.ne, ast.Lt: operator.lt,
           ast.LtE: operator.le, ast.Gt: operator.gt, ast.GtE: operator.ge}  # fmt: skip


def _eval_node(node: ast.AST) -> Any:
    if isinstance(node, ast.Expression):
        return _eval_node(node.body)
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float, bool)):
        return node.value
    if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
        return _BINOPS[type(node.op)](_eval_node(node.left), _eval_node(node.right))
    if isinstance(node, ast.UnaryOp):
        v = _eval_node(node.operand)
        if isinstance(node.op, ast.USub):
            return -v
        if isinstance(node.op, ast.UAdd):
            return v
        if isinstance(node.op, ast.Not):
            return not v
    if isinstance(node, ast.BoolOp):
        vals = [_eval_node(v) for v in node.values]
        return all(vals) if isinstance(node.op, ast.And) else any(vals)
    if isinstance(node, ast.Compare) and len(node.ops) == 1 and type(node.ops[0]) in _CMPOPS:
        return _CMPOPS[type(node.ops[0])](_eval_node(node.left), _eval_node(node.comparators[0]))
    if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
            and node.func.id in _FUNCS and not node.keywords):  # fmt: skip
        return _FUNCS[node.func.id](*(_eval_node(a) for a in node.args))
    raise ValueError(f"{type(node).__name__} is not an OpenSCENARIO expression")


def evaluate(expression: str, params: Mapping[str, Any]) -> Any:
    """The value of an OpenSCENARIO expression (the text inside ``${…}``).

    Numbers, ``$name`` parameters, ``+ - * / %``, parentheses, comparisons, ``not``,
    ``and``, ``or`` and ``round floor ceil sqrt pow``; raises ``ValueError`` otherwise.
    """

    def value(m: re.Match[str]) -> str:
        name = m.group(1)
        if name not in params:
            raise ValueError(f"parameter ${name} is not declared")
        v = params[name]
        if isinstance(v, str):
            raise ValueError(f"parameter ${name} is a string ({v!r}), not a number")
        return repr(v)

    text = _PARAM.sub(value, expression)
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError:
        raise ValueError(f"cannot parse expression {expression!r}") from None
    try:
        return _eval_node(tree)
    except ZeroDivisionError:
        raise ValueError(f"division by zero in {expression!r}") from None


def parse_params(items: list[str] | tuple[str, ...] | None) -> dict[str, str]:
    """``NAME=VALUE`` strings (``--param``) as a mapping; a malformed one refused."""
    out: dict[str, str] = {}
    for item in items or ():
        name, sep, value = str(item).partition("=")
        if not sep or not name.strip():
            raise ConfigError(f"param must be NAME=VALUE, got param={item!r}")
        out[name.strip()] = value.strip()
    return out


def typed(name: str, kind: str, text: str, given: bool) -> Any:
    """A parameter's value as its declared type; a bad one refused naming the parameter."""
    where = f"param {name}" if given else f"ParameterDeclaration {name}"
    try:
        if kind == "double":
            v = float(text)
            if not math.isfinite(v):
                raise ValueError
            return v
        if kind in ("integer", "unsignedInt", "unsignedShort", "int"):
            v = int(text)
            if kind.startswith("unsigned") and v < 0:
                raise ValueError
            return v
        if kind == "boolean":
            if text.lower() not in ("true", "false"):
                raise ValueError
            return text.lower() == "true"
        return text
    except ValueError:
        raise ConfigError(f"{where} must be a {kind}, got {name}={text}") from None


def constraint_groups(d: Any, kind: str, resolve: Any) -> list[Any]:
    """One predicate per ``ConstraintGroup`` (all of its ValueConstraints, resolved)."""
    out = []
    for g in d.constraint_groups:
        checks = []
        for vc in g.value_constraints:
            rule = RULES[vc.rule.get_name()]
            ref = typed(d.name, kind, str(resolve(str(vc.value))), False)
            checks.append((rule, ref))
        out.append(lambda v, checks=checks: all(rule(v, ref) for rule, ref in checks))
    return out


def describe_constraints(d: Any) -> str:
    """A declaration's ConstraintGroups in words: ``greaterThan 0.0 and lessOrEqual 60.0``."""
    groups = [" and ".join(f"{vc.rule.get_name()} {vc.value}" for vc in g.value_constraints)
              for g in d.constraint_groups]  # fmt: skip
    return " or ".join(f"({g})" if len(groups) > 1 else g for g in groups)
