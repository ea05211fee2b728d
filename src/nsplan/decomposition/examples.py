"""In-context examples: shipped, hand-checked ones for the benchmark domains, built ones else.

A decomposition example is a solved problem with a step-by-step explanation and its
subgoals (paper III-B's one-shot example). The three paper domains ship one each as package
data (``examples/<domain>/decomposition.json``), checked by a test: the plan validates and
every subgoal holds, in order, at a point of the plan. For any other domain an example is
built from the task itself: its own objects, a start state reached by a seeded random walk
from the initial state, a goal of atoms a further walk made true, solved by the in-process
search; subgoals are read off the plan (goal literals in the order they become true for
good). The MCTS planner cuts such solved examples into (state, subgoal, sub-plan) triples
(``nsplan.mcts.examples``).
"""

from __future__ import annotations

import json
import random
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from nsplan.domains import identify
from nsplan.errors import ConfigError, NsplanError
from nsplan.model import Literal, Plan, validate
from nsplan.planners.base import Budget
from nsplan.prompts import example_text

if TYPE_CHECKING:
    from nsplan.model import Atom, Task

__all__ = [
    "DecompositionExample",
    "build_example",
    "decomposition_example",
    "explain_plan",
    "load_example",
    "subgoals_from_plan",
]


@dataclass(frozen=True, slots=True)
class DecompositionExample:
    """A solved problem with its explanation and subgoals (literal strings per subgoal)."""

    problem_pddl: str
    plan: tuple[str, ...]
    explanation: str
    subgoals: tuple[tuple[str, ...], ...]
    source: str

    def to_record(self) -> dict[str, Any]:
        """Return the JSON form the example files use."""
        return {
            "problem_pddl": self.problem_pddl,
            "plan": list(self.plan),
            "explanation": self.explanation,
            "subgoals": [list(sg) for sg in self.subgoals],
            "source": self.source,
        }


def load_example(domain_name: str) -> DecompositionExample | None:
    """Return the shipped example of a benchmark domain (registry name), or None."""
    text = example_text(domain_name, "decomposition.json")
    if text is None:
        return None
    data = json.loads(text)
    return DecompositionExample(
        problem_pddl=data["problem_pddl"],
        plan=tuple(data["plan"]),
        explanation=data["explanation"],
        subgoals=tuple(tuple(sg) for sg in data["subgoals"]),
        source=f"shipped:{domain_name}",
    )


def decomposition_example(task: Task, seed: int = 0) -> DecompositionExample:
    """Return the shipped example for the task's domain, or build one from the task.

    The shipped example is used only where it fits: its problem must parse against the
    task's own domain and its plan be valid there (a renamed copy or the untyped variant of
    a benchmark domain is the benchmark, but its example may not be written for it). The
    check runs once per domain.
    """
    name = identify(task.domain)
    shipped = load_example(name) if name is not None else None
    if shipped is not None and task.domain.remember(
        "shipped-decomposition-example-fits", lambda: _fits(task, shipped)
    ):
        return shipped
    return build_example(task, random.Random(seed))


def _fits(task: Task, example: DecompositionExample) -> bool:
    from nsplan.pddl import parse_problem

    try:
        solved = parse_problem(task.domain, example.problem_pddl)
        return validate(solved, Plan.of(example.plan)).valid
    except NsplanError:
        return False


def subgoals_from_plan(task: Task, plan: Plan) -> tuple[tuple[Literal, ...], ...]:
    """Read subgoals off a valid plan: goal literals in the order they become true for good.

    Literals that become true at the same step form one subgoal; each subgoal is
    cumulative (keeps the ones before), as the agenda's are.
    """
    states = [task.init]
    for step in plan:
        states.append(task.ground(step.name, step.args).apply(states[-1]))
    settled: dict[int, list[Literal]] = {}
    for lit in task.goal:
        t = len(states) - 1
        while t > 0 and lit.holds(states[t - 1]):
            t -= 1
        if t > 0:
            settled.setdefault(t, []).append(lit)
    out: list[tuple[Literal, ...]] = []
    acc: list[Literal] = []
    for t in sorted(settled):
        acc.extend(settled[t])
        out.append(tuple(acc))
    return tuple(out) or (tuple(task.goal),)


def explain_plan(task: Task, plan: Plan, subgoals: tuple[tuple[Literal, ...], ...]) -> str:
    """Explain a plan step by step: which subgoal each run of steps reaches, and how.

    The text is derived from the plan, so it is true by construction.
    """
    lines: list[str] = []
    state = task.init
    remaining = list(subgoals)
    segment: list[str] = []
    for step in plan:
        action = task.ground(step.name, step.args)
        added = sorted(f"({a[0]} {' '.join(a[1])})".replace(" )", ")") for a in action.add - state)
        state = action.apply(state)
        segment.append(f"{step} makes {' '.join(added) if added else 'no new fact'} true")
        if remaining and all(lit.holds(state) for lit in remaining[0]):
            done = remaining.pop(0)
            lines.append(
                f"To reach {' '.join(str(x) for x in done)}: " + "; then ".join(segment) + "."
            )
            segment = []
    if segment:
        lines.append("Finally: " + "; then ".join(segment) + ".")
    return "\n".join(lines)


#: Random walks ``build_example`` tries before it gives up.
_WALKS = 8


def build_example(
    task: Task, rng: random.Random, *, walk: int = 6, goal_atoms: int = 3
) -> DecompositionExample:
    """Build a small solved example from the task's own objects (see the module doc).

    A walk on a small problem often comes back to where it began (pick a block up, put it
    down): up to ``_WALKS`` walks are tried, each longer than the one before. Raises
    ConfigError if no example can be built (no walk changes anything, or the search cannot
    solve the walked problem in its small budget).
    """
    from nsplan.planners.search import WeightedAStar

    fluent: list[Atom] = []
    for attempt in range(_WALKS):
        start = _walk(task, task.init, walk + attempt, rng)
        end = _walk(task, start, walk + attempt, rng)
        fluent = sorted(a for a in end - start if a[0] not in task.static_predicates)
        if fluent:
            break
    if not fluent:
        raise ConfigError(
            f"cannot build an example for {task.domain_name}: {_WALKS} random walks changed nothing"
        )
    chosen = sorted(rng.sample(fluent, min(goal_atoms, len(fluent))))
    example = task.with_problem(
        init=start, goal=[Literal(a) for a in chosen], name=f"{task.domain_name}-example"
    )
    result = WeightedAStar(weight=float("inf"), max_states=20_000).solve(
        example, Budget(time_s=5.0)
    )
    if result.plan is None or not validate(example, result.plan).valid:
        raise ConfigError(f"cannot build an example for {task.domain_name}: {result.message}")
    subgoals = subgoals_from_plan(example, result.plan)
    return DecompositionExample(
        problem_pddl=example.problem_pddl(),
        plan=tuple(str(s) for s in result.plan),
        explanation=explain_plan(example, result.plan, subgoals),
        subgoals=tuple(tuple(str(lit) for lit in sg) for sg in subgoals),
        source="built:random-walk",
    )


def _walk(task: Task, state: frozenset[Atom], steps: int, rng: random.Random) -> frozenset[Atom]:
    succ = task.successor_generator()
    for _ in range(steps):
        options = succ.applicable(state)
        if not options:
            break
        state = rng.choice(options).apply(state)
    return state
