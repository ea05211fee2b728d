"""The whitelist check: a robot program is accepted only as plain calls that replay the plan.

The accepted subset is deliberately tiny: a module of expression statements, each a call of
a whitelisted primitive whose arguments are object names (string literals, or bare names of
task objects), positional or as ``param=...`` keywords; docstrings, comments and ``pass``
are allowed. Everything else (imports, attribute access, assignments, loops, function or
class definitions, ``with``/``try``, any other call, any other expression) is rejected with
the line it is on. Loops are rejected rather than unrolled: a program that replays a plan
needs none, and a checker that has to evaluate code to know what it does is no longer a
whitelist. Nothing is ever executed; the result is the list of calls.
"""

from __future__ import annotations

import ast

from nsplan.errors import RobotProgramError
from nsplan.model import Plan, Task
from nsplan.robot.primitives import Call, PrimitiveSet
from nsplan.robot.program import RobotProgram

#: Calls that are never primitives, named in the error so the reader sees what was attempted.
_DANGEROUS = frozenset(
    {"exec", "eval", "compile", "__import__", "open", "getattr", "setattr", "globals", "input"}
)


def check_program(
    source: str, task: Task, plan: Plan, *, primitives: PrimitiveSet, translator: str = "checked"
) -> RobotProgram:
    """Parse ``source`` and accept it only if it is a safe replay of ``plan``.

    Raises ``RobotProgramError(line, message)`` naming the first offending line.
    """
    try:
        tree = ast.parse(source, mode="exec")
    except SyntaxError as exc:
        raise RobotProgramError(exc.lineno, f"not valid Python: {exc.msg}") from None
    known = frozenset(task.objects) | frozenset(primitives.literals)
    calls: list[Call] = []
    lines: list[int] = []
    for stmt in tree.body:
        call = _statement_call(stmt, primitives, known)
        if call is not None:
            calls.append(call)
            lines.append(stmt.lineno)
    _check_replay(calls, lines, plan, primitives)
    return RobotProgram(source, tuple(calls), translator, primitives, tuple(lines))


def _statement_call(stmt: ast.stmt, prims: PrimitiveSet, known: frozenset[str]) -> Call | None:
    """Return the call a statement makes, None for a docstring or ``pass``, or raise."""
    line = stmt.lineno
    _reject_forbidden_nodes(stmt)
    if isinstance(stmt, ast.Pass):
        return None
    if not isinstance(stmt, ast.Expr):
        raise RobotProgramError(
            line,
            f"{type(stmt).__name__} statements are not allowed: a robot program is a "
            "straight-line sequence of primitive calls",
        )
    value = stmt.value
    if isinstance(value, ast.Constant) and isinstance(value.value, str):
        return None  # a docstring
    if not isinstance(value, ast.Call):
        raise RobotProgramError(line, "only primitive calls are allowed as statements")
    if not isinstance(value.func, ast.Name):
        raise RobotProgramError(line, "only a primitive may be called, by its bare name")
    name = value.func.id
    prim = prims.get(name)
    if prim is None:
        if name in _DANGEROUS:
            raise RobotProgramError(line, f"call of {name}() is not allowed")
        allowed = ", ".join(p.name for p in prims.primitives)
        raise RobotProgramError(line, f"unknown primitive {name!r} (allowed: {allowed})")
    args = [_object_arg(a, known, line) for a in value.args]
    by_keyword: dict[str, str] = {}
    for kw in value.keywords:
        if kw.arg is None:
            raise RobotProgramError(line, "**kwargs are not allowed")
        if kw.arg not in prim.params:
            raise RobotProgramError(line, f"{prim.signature()} has no parameter {kw.arg!r}")
        by_keyword[kw.arg] = _object_arg(kw.value, known, line)
    for param in prim.params[len(args) :]:
        if param not in by_keyword:
            break
        args.append(by_keyword.pop(param))
    if by_keyword or len(args) != len(prim.params):
        raise RobotProgramError(
            line, f"{name}() needs exactly the arguments {prim.signature()}, got a different set"
        )
    return (name, tuple(args))


def _reject_forbidden_nodes(stmt: ast.stmt) -> None:
    """Reject imports and attribute access anywhere in a statement, with their line."""
    for node in ast.walk(stmt):
        if isinstance(node, ast.Import | ast.ImportFrom):
            raise RobotProgramError(node.lineno, "imports are not allowed")
        if isinstance(node, ast.Attribute):
            raise RobotProgramError(
                node.lineno, f"attribute access ({ast.unparse(node)}) is not allowed"
            )


def _object_arg(node: ast.expr, known: frozenset[str], line: int) -> str:
    """Read one argument: a string literal or a bare name, which must name a known object."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        value = node.value.lower()
    elif isinstance(node, ast.Name):
        value = node.id.lower()
    elif isinstance(node, ast.Starred):
        raise RobotProgramError(line, "*args are not allowed")
    else:
        raise RobotProgramError(line, f"argument {ast.unparse(node)} is not an object name")
    if value not in known:
        raise RobotProgramError(line, f"unknown object {value!r}")
    return value


def _check_replay(calls: list[Call], lines: list[int], plan: Plan, prims: PrimitiveSet) -> None:
    """Require the calls to be exactly the plan's steps, in order, one call per step."""
    try:
        expected = prims.expected_calls(plan)
    except KeyError as exc:
        raise RobotProgramError(
            None, f"the plan uses action {exc.args[0]!r}, which has no primitive"
        ) from None
    for index, (got, want) in enumerate(zip(calls, expected, strict=False)):
        if got != want:
            raise RobotProgramError(
                lines[index],
                f"call {index + 1} {_show(got)} does not replay plan step {index + 1} "
                f"{plan.steps[index]} (expected {_show(want)})",
            )
    if len(calls) > len(expected):
        raise RobotProgramError(
            lines[len(expected)],
            f"call {len(expected) + 1} {_show(calls[len(expected)])} is beyond the plan's "
            f"{len(expected)} step(s)",
        )
    if len(calls) < len(expected):
        missing = len(calls)
        raise RobotProgramError(
            lines[-1] if lines else None,
            f"the program stops after {len(calls)} call(s); plan step {missing + 1} "
            f"{plan.steps[missing]} (expected {_show(expected[missing])}) is missing",
        )


def _show(call: Call) -> str:
    return f"{call[0]}({', '.join(call[1])})"
