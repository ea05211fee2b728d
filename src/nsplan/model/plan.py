"""Plans and the IPC plan-file format: ``(action arg1 arg2)`` per line, ``;`` comments."""

from __future__ import annotations

import re
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

from nsplan.errors import PlanFormatError

_STEP = re.compile(
    r"^\s*(?:\d+(?:\.\d+)?\s*:\s*)?\(\s*([^()\s]+)((?:\s+[^()\s]+)*)\s*\)\s*(?:\[[^\]]*\])?\s*$"
)


@dataclass(frozen=True, slots=True)
class PlanStep:
    """One plan step: an action name and its arguments, lower-case."""

    name: str
    args: tuple[str, ...] = ()

    def __str__(self) -> str:
        return f"({self.name} {' '.join(self.args)})" if self.args else f"({self.name})"


@dataclass(frozen=True, slots=True)
class Plan:
    """A sequential plan."""

    steps: tuple[PlanStep, ...] = ()

    def __len__(self) -> int:
        return len(self.steps)

    def __iter__(self) -> Iterator[PlanStep]:
        return iter(self.steps)

    def __add__(self, other: Plan) -> Plan:
        return Plan(self.steps + other.steps)

    @classmethod
    def of(cls, steps: Iterable[PlanStep | tuple[str, ...] | str]) -> Plan:
        """Build a plan from steps, ``(name, arg, ...)`` tuples or ``"(name arg ...)"`` strings."""
        out: list[PlanStep] = []
        for s in steps:
            if isinstance(s, PlanStep):
                out.append(s)
            elif isinstance(s, str):
                out.extend(parse_plan(s).steps)
            else:
                out.append(PlanStep(s[0].lower(), tuple(a.lower() for a in s[1:])))
        return cls(tuple(out))


def parse_plan(text: str, source: str | Path | None = None) -> Plan:
    """Parse IPC plan text; case-insensitive; ``;`` starts a comment.

    Also accepts the timestamped form ``0.001: (a x) [1]`` that temporal planners and VAL
    write. Anything else on a line is a ``PlanFormatError`` naming the line.
    """
    steps: list[PlanStep] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split(";", 1)[0].strip()
        if not line:
            continue
        m = _STEP.match(line)
        if m is None:
            raise PlanFormatError(f"expected '(action arg ...)', got {line[:60]!r}", source, number)
        steps.append(PlanStep(m.group(1).lower(), tuple(m.group(2).lower().split())))
    return Plan(tuple(steps))


def read_plan(path: str | Path) -> Plan:
    """Read an IPC plan file (a byte-order mark at its start is dropped, as VAL does)."""
    try:
        text = Path(path).read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise PlanFormatError(f"cannot read plan file: {exc}", path) from exc
    return parse_plan(text, path)


def format_plan(plan: Plan, cost: int | None = None) -> str:
    """Write a plan as IPC plan text, with Fast Downward's closing cost comment."""
    lines = [str(s) for s in plan.steps]
    total = len(plan.steps) if cost is None else cost
    lines.append(f"; cost = {total} ({'unit cost' if cost is None else 'general cost'})")
    return "\n".join(lines) + "\n"


def write_plan(path: str | Path, plan: Plan, cost: int | None = None) -> None:
    """Write an IPC plan file (via a temporary file, so a crash never leaves half a plan)."""
    target = Path(path)
    tmp = target.with_name(f".{target.name}.tmp")
    tmp.write_text(format_plan(plan, cost), encoding="utf-8")
    tmp.replace(target)
