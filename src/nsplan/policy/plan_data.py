"""How plan examples are made: which prompt, which sub-problems, and whether every suffix.

The first adapter (``plan_policy_v1``) learned from the goal agenda's sub-problems, whose
subgoal can be the whole goal (Gripper-new n = 4: one 6-literal subgoal), in a prompt that
shows the subgoal whole. The second (``plan_policy_v2``) is asked short questions instead:

- ``subgoals``: which decomposer splits the goal. ``agenda`` is v1's; ``landmarks`` is
  ``LandmarkDecomposer`` (the agenda refined by ordered fact landmarks); ``literal`` is the
  agenda's order with one new goal literal per subgoal (cumulative, so every earlier one is
  kept), so each sub-problem opens exactly one literal. ``literal`` is the default for v2:
  on the three domains it gave the shortest sub-plans (docs/policy.md, "v2 (prepared)").
- ``suffixes``: every state along a target sub-plan, with the same subgoal, is an example
  too; its target is the rest of the plan, which is a shortest plan from there (a shorter
  one would shorten the whole), and its open goal shrinks as the plan reaches literals.
  One sub-plan of k steps gives k examples.

Plan examples are deduplicated by content hash across the whole file (``unique_plans``):
suffixes of different problems meet in the same states, and one (state, subgoal) pair
taught twice is only weight on it.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

from nsplan.errors import ConfigError
from nsplan.model import Literal, Plan

if TYPE_CHECKING:
    from nsplan.decomposition.base import Decomposer, Decomposition
    from nsplan.model import State, Task
    from nsplan.planners import Budget
    from nsplan.policy.data import ProblemExamples

__all__ = [
    "PROMPTS",
    "SUBGOAL_MODES",
    "SUFFIX_STRIDE",
    "V1_DATA",
    "LiteralDecomposer",
    "PlanData",
    "make_decomposer",
    "prompt_matches",
    "suffixes",
    "unique_plans",
]

#: The plan prompts a policy can be trained on (files under ``nsplan/prompts/``).
PROMPTS = ("plan_policy_v1", "plan_policy_v2")
#: The decomposers that can hand out the training sub-problems.
SUBGOAL_MODES = ("agenda", "landmarks", "literal")
#: A suffix's part number is ``sub_part * SUFFIX_STRIDE + k`` (k steps into the sub-plan).
SUFFIX_STRIDE = 1000
#: The probes' and dry runs' time limit in the new modes: far above what their state caps take.
_PROBE_S = 30.0


@dataclass(frozen=True, slots=True)
class PlanData:
    """The recipe of the plan examples: prompt, sub-problem decomposer, suffixes or not.

    The default is v1's recipe, so data made without options is what it always was.
    """

    prompt: str = "plan_policy_v1"
    subgoals: str = "agenda"
    suffixes: bool = False

    def __post_init__(self) -> None:
        if self.prompt not in PROMPTS:
            raise ConfigError(f"unknown plan prompt {self.prompt!r}; known: {', '.join(PROMPTS)}")
        if self.subgoals not in SUBGOAL_MODES:
            raise ConfigError(
                f"unknown subgoal mode {self.subgoals!r}; known: {', '.join(SUBGOAL_MODES)}"
            )

    @property
    def dedupe(self) -> bool:
        """Tell whether plan examples are deduplicated by content (not v1's recipe)."""
        return self != V1_DATA

    def to_record(self) -> dict[str, object]:
        """Return the JSON form (the data summary, the manifest)."""
        return {"prompt": self.prompt, "subgoals": self.subgoals, "suffixes": self.suffixes}


#: v1's recipe, the default wherever a recipe is optional.
V1_DATA = PlanData()


class LiteralDecomposer:
    """The goal agenda's order, one new goal literal per subgoal (cumulative).

    Each agenda subgoal adds a group of literals; here the group is split so that every
    sub-problem has one open literal beyond what the plan before it reached (a literal the
    sub-plan before it reached by the way makes the subgoal hold already: skipped).
    """

    def __init__(self, agenda: Decomposer | None = None) -> None:
        self._agenda = agenda

    @property
    def name(self) -> str:
        """Return the record name."""
        return "literal"

    def decompose(
        self, task: Task, state: State, goal: Sequence[Literal], budget: Budget
    ) -> Decomposition:
        """Return the agenda's subgoals split into one-literal steps."""
        from nsplan.decomposition.agenda import AgendaDecomposer
        from nsplan.decomposition.base import Decomposition, finish_subgoals

        source = self._agenda if self._agenda is not None else AgendaDecomposer()
        agenda = source.decompose(task, state, goal, budget)
        steps: list[tuple[Literal, ...]] = []
        acc: list[Literal] = []
        for subgoal in agenda.subgoals:
            for lit in subgoal:
                if lit not in acc:
                    acc.append(lit)
                    steps.append(tuple(acc))
        notes: list[dict[str, Any]] = []
        subgoals = finish_subgoals(steps, goal, state, notes)
        return Decomposition(subgoals, {"decomposer": "literal", "notes": notes})


def make_decomposer(mode: str) -> Decomposer:
    """Return the decomposer of a subgoal mode (``SUBGOAL_MODES``)."""
    from nsplan.decomposition.agenda import AgendaDecomposer
    from nsplan.decomposition.landmarks import LandmarkDecomposer

    if mode == "agenda":
        return AgendaDecomposer()  # v1's, as it was (its 0.3 s probes bind under load)
    # The state caps (1,000 per probe or dry run), not the clock, end the searches of the new
    # modes: the same seeds give the same examples on a loaded machine too.
    agenda = AgendaDecomposer(probe_time_s=_PROBE_S)
    if mode == "landmarks":
        return LandmarkDecomposer(agenda=agenda, dry_run_s=_PROBE_S)
    if mode == "literal":
        return LiteralDecomposer(agenda)
    raise ConfigError(f"unknown subgoal mode {mode!r}; known: {', '.join(SUBGOAL_MODES)}")


def suffixes(task: Task, plan: Plan) -> list[tuple[int, Task, Plan]]:
    """Return (k, sub-task from the state k steps in, the rest of the plan) for every k.

    k = 0 is the task itself; the last suffix is one step. The states are the plan's own,
    applied with the applicability check, so a plan that does not apply raises.
    """
    out: list[tuple[int, Task, Plan]] = [(0, task, plan)]
    state = task.init
    for k, step in enumerate(plan.steps[:-1], start=1):
        state = task.ground(step.name, step.args).apply(state)
        out.append((k, task.with_problem(init=state), Plan(plan.steps[k:])))
    return out


def prompt_matches(prompt: str, text: str) -> bool:
    """Tell whether ``text`` is a rendering of the plan prompt ``prompt`` (its fixed lines).

    Training checks a given examples file against ``--prompt`` with this, so an adapter's
    manifest cannot name a prompt its examples were not written in.
    """
    from nsplan.prompts import prompt_text

    parts = re.split(r"\$\{?[a-z_]+\}?", prompt_text(prompt))
    return re.fullmatch(".*".join(re.escape(part) for part in parts), text, re.DOTALL) is not None


def unique_plans(made: Iterable[ProblemExamples]) -> Iterator[tuple[ProblemExamples, int]]:
    """Yield each problem's examples without plan examples seen before, and how many dropped.

    Plan examples are compared by content hash (same prompt recipe, so the same hash is
    the same prompt); the other tasks are kept as they are.
    """
    seen: set[str] = set()
    for item in made:
        kept = []
        for ex in item.examples:
            if ex.task == "plan":
                if ex.content in seen:
                    continue
                seen.add(ex.content)
            kept.append(ex)
        yield replace(item, examples=tuple(kept)), len(item.examples) - len(kept)
