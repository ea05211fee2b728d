"""The checked robot program value and how a call list is written as Python text."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from nsplan.model import Plan
from nsplan.robot.primitives import Call, PrimitiveSet


@dataclass(frozen=True, slots=True)
class RobotProgram:
    """A robot program that passed the whitelist check, with the calls it makes.

    ``source`` is the Python text (never executed: the simulator interprets ``calls``);
    ``translator`` says how it was made: ``"domain"``, ``"generic"``, ``"llm"``, or
    ``"llm+fallback"`` when the model's program failed the check and the deterministic one
    was used instead (``llm_error`` then says why, ``llm_text`` holds the model's answer).
    """

    source: str
    calls: tuple[Call, ...]
    translator: str
    primitives: PrimitiveSet
    lines: tuple[int, ...] = ()
    llm_text: str | None = None
    llm_error: str | None = None

    @property
    def domain(self) -> str:
        """Return the name of the primitive set: a benchmark domain or ``"generic"``."""
        return self.primitives.name

    def to_record(self) -> dict[str, Any]:
        """Return a JSON-able description: how it was made, its calls and its primitives."""
        return {
            "translator": self.translator,
            "domain": self.domain,
            "calls": [[name, list(args)] for name, args in self.calls],
            "primitives": [p.signature() for p in self.primitives.primitives],
            "llm_text": self.llm_text,
            "llm_error": self.llm_error,
            "source": self.source,
        }


def render_source(calls: tuple[Call, ...], plan: Plan, prims: PrimitiveSet, title: str) -> str:
    """Write ``calls`` as a straight-line Python program, each call commented with its step.

    Arguments are string literals so the text is valid Python whatever the object names are
    (``ball-1`` is not an identifier).
    """
    sigs = ", ".join(p.signature() for p in prims.primitives)
    lines = [
        '"""Robot program: one primitive call per plan step, in the plan\'s order.',
        "",
        f"Plan: {title}, {len(calls)} step(s).",
        f"Primitives ({prims.name}): {sigs}.",
        "Checked by nsplan.robot.check_program; the simulator interprets the calls, never exec.",
        '"""',
        "",
    ]
    for index, ((name, args), step) in enumerate(zip(calls, plan.steps, strict=True), start=1):
        text = f"{name}({', '.join(_quote(a) for a in args)})"
        lines.append(f"{text}  # {index}: {step}")
    return "\n".join(lines) + "\n"


def _quote(arg: str) -> str:
    return '"' + arg.replace("\\", "\\\\").replace('"', '\\"') + '"'
