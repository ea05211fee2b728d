"""Training data for the offline policy, made by nsplan itself from the generators.

Three tasks, each in exactly the prompt its stage sends at run time:

- ``plan``: a sub-problem the MCTS planner is asked to solve (its init is the state reached,
  its goal the subgoal), prompted with ``plan_prompt(task, (), version=POLICY_PROMPT)``; the
  target is a shortest sub-plan, one action per line. Sub-problems are the ones the
  pipeline hands its subgoal planner: the goal-agenda decomposer splits the goal, the
  states are those reached along the joined plan (``NeuroSymbolicPlanner`` with a recording
  subgoal planner). ``plan`` examples of the *whole* problem (what ``mcts-nodecomp`` asks)
  are added for small sizes.
- ``decompose``: the LLM decomposer's prompt for the whole problem; the target is the
  agenda decomposer's cumulative subgoals, numbered as the one-shot example writes them.
- ``formulate``: the formulation prompt (domain, one-shot example, the generator's scene
  and goal texts); the target is the generator's own problem PDDL.

Targets come from the breadth-first search (shortest plans, in-process, deterministic) and,
when it exceeds its state cap, from Fast Downward (``seq-opt-lmcut``, then ``lama-first``).
Reading chosen: the issue asks for Fast Downward sub-plans; a Fast Downward process costs
0.2-0.5 s to start per sub-problem, while breadth-first search solves these sub-problems in
milliseconds with plans as short as an optimal Fast Downward configuration's, and its tie
breaking is deterministic, so the same seeds give the same bytes. Every target is
validated against its task (``nsplan.model.validate``) before it is kept.

Held out by content, not by seed: training problems use seeds from ``TRAIN_SEED_BASE`` up
and the sweep and the evaluation seed 0, but different seeds can generate the same problem
(Blocksworld-new at n = 2 has two problems in all). So every example carries the content
hash of its (sub-)problem (``nsplan.model.problem_hash`` / ``content_hash``), and a training
set is made against a ``HeldOut`` (``nsplan.policy.heldout``): a problem whose hash is held
out gives no example at all, a sub-problem whose hash is held out gives no plan example, and
both are counted (``Skipped``).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from nsplan.domains import get_domain
from nsplan.errors import ConfigError
from nsplan.llm import ChatMessage
from nsplan.mcts.sampling import plan_prompt
from nsplan.model import Plan, Task, content_hash, problem_hash, validate
from nsplan.planners import Budget, Planner, PlanResult, make_planner
from nsplan.planners.search import BreadthFirstSearch
from nsplan.policy.example_file import TrainingExample, read_examples, write_examples
from nsplan.policy.plan_data import (
    SUFFIX_STRIDE,
    V1_DATA,
    PlanData,
    make_decomposer,
    suffixes,
    unique_plans,
)

__all__ = [
    "POLICY_PROMPT",
    "SUBPROBLEM_TIME_S",
    "TASKS",
    "TRAIN_SEED_BASE",
    "HoldsContent",
    "PlanData",
    "ProblemExamples",
    "Skipped",
    "TrainingExample",
    "generate_examples",
    "generate_problem_examples",
    "problem_examples",
    "plan_text",
    "load_generated",
    "read_examples",
    "subproblems",
    "training_items",
    "write_examples",
]

#: The plan-sampling prompt the policy is trained on and the MCTS planner then uses.
POLICY_PROMPT = "plan_policy_v1"
#: The training tasks, in the order they are generated per problem.
TASKS = ("plan", "decompose", "formulate")
#: Training problems use seeds >= this; the sweep and the evaluation use seed 0 (which
#: alone does not keep them apart: see the module docstring).
TRAIN_SEED_BASE = 1000
#: The time the pipeline gets to hand out one problem's sub-problems.
SUBPROBLEM_TIME_S = 30.0
_BFS_STATES = 5_000
_WHOLE_MAX_N = 3
_FD_TIME_S = 5.0


class HoldsContent(Protocol):
    """What training must leave out, by content hash (``nsplan.policy.heldout.HeldOut``).

    A protocol, so that the data generation, which ``heldout`` builds on, does not import it
    back.
    """

    def holds_content(self, digest: str) -> bool:
        """Tell whether a (state, goal) pair with this hash is held out."""
        ...


@dataclass(frozen=True, slots=True)
class Skipped:
    """What a held-out set kept out of a training set."""

    #: Training problems that are held-out problems (or sub-problems): no example at all.
    problems: int = 0
    #: Sub-problems of kept training problems that are held out: no plan example.
    subproblems: int = 0

    def __add__(self, other: Skipped) -> Skipped:
        return Skipped(self.problems + other.problems, self.subproblems + other.subproblems)

    def to_record(self) -> dict[str, int]:
        """Return the JSON form."""
        return {"problems": self.problems, "subproblems": self.subproblems}


@dataclass(frozen=True, slots=True)
class ProblemExamples:
    """The examples one training problem gave, and what was skipped as held out."""

    problem: str
    examples: tuple[TrainingExample, ...]
    skipped: Skipped


def plan_text(plan: Plan) -> str:
    """Write a plan as the policy should: one ``(name arg ...)`` per line, nothing else."""
    return "\n".join(str(step) for step in plan.steps)


class _Recorder:
    """A subgoal planner that solves with shortest plans and keeps every solved sub-task."""

    name = "policy-data"

    def __init__(self) -> None:
        self.solved: list[tuple[Task, Plan]] = []
        self._bfs = BreadthFirstSearch(max_states=_BFS_STATES)

    def solve(self, task: Task, budget: Budget) -> PlanResult:
        result = _shortest(task, self._bfs, budget)
        if result.status.solved and result.plan is not None and result.plan.steps:
            self.solved.append((task, result.plan))
        return result


def _shortest(task: Task, bfs: Planner, budget: Budget) -> PlanResult:
    result = bfs.solve(task, budget)
    if result.status.solved:
        return result
    for alias in ("seq-opt-lmcut", "lama-first"):
        result = make_planner("fd", alias=alias).solve(task, Budget(time_s=_FD_TIME_S))
        if result.status.solved:
            return result
    return result


def _checked(task: Task, plan: Plan, what: str) -> str:
    report = validate(task, plan)
    if not report.valid:
        raise ConfigError(f"{what}: the target plan does not validate: {report.describe()}")
    return plan_text(plan)


def subproblems(task: Task, budget: Budget, subgoals: str = "agenda") -> list[tuple[Task, Plan]]:
    """Return the sub-problems the pipeline hands its subgoal planner, each with a shortest plan.

    The decomposer of ``subgoals`` (``nsplan.policy.plan_data``; the goal agenda by default)
    splits the goal; each sub-task starts in the state the sub-plans before it reached
    (``NeuroSymbolicPlanner`` with a recording subgoal planner).
    """
    from nsplan.pipeline.planner import NeuroSymbolicPlanner

    recorder = _Recorder()
    decomposer = make_decomposer(subgoals)
    NeuroSymbolicPlanner(decomposer, recorder, eliminate=False).solve(task, budget)
    return recorder.solved


def load_generated(domain_name: str, n: int, seed: int, index: int) -> Task:
    """Generate one benchmark problem and read it as a task."""
    from nsplan.pddl import parse_problem

    problem = get_domain(domain_name).generate(n, seed, index)
    return parse_problem(_parsed_domain(domain_name), problem.problem_pddl)


def problem_examples(
    domain_name: str,
    n: int,
    seed: int,
    index: int,
    tasks: Sequence[str] = TASKS,
    *,
    heldout: HoldsContent | None,
    time_s: float = SUBPROBLEM_TIME_S,
    plan_data: PlanData = V1_DATA,
) -> ProblemExamples:
    """Make the training examples of one generated problem, leaving out what is held out.

    ``heldout`` is required so that no caller makes training data without saying what it
    keeps out; ``None`` keeps nothing out (for looking at examples, not for training).
    ``plan_data`` is the plan examples' recipe (prompt, sub-problems, suffixes); with
    suffixes, each suffix is checked against ``heldout`` by its own content hash, and its
    part is ``sub_part * SUFFIX_STRIDE + k`` (k steps in; the whole problem's ``-1 - k``).
    """
    from nsplan.decomposition.agenda import AgendaDecomposer
    from nsplan.decomposition.examples import decomposition_example
    from nsplan.decomposition.llm import decomposition_prompt
    from nsplan.formulation import formulation_example
    from nsplan.formulation.formulate import formulation_messages
    from nsplan.pddl import parse_problem

    unknown = sorted(set(tasks) - set(TASKS))
    if unknown:
        raise ConfigError(f"unknown training task(s) {unknown}; known: {', '.join(TASKS)}")
    domain = get_domain(domain_name)
    problem = domain.generate(n, seed, index)
    task = parse_problem(_parsed_domain(domain_name), problem.problem_pddl)
    digest = problem_hash(task)
    if heldout is not None and heldout.holds_content(digest):
        return ProblemExamples(digest, (), Skipped(problems=1))
    out: list[TrainingExample] = []
    skipped_subs = 0

    def example(
        kind: str, part: int, messages: Sequence[ChatMessage], target: str, content: str
    ) -> TrainingExample:
        return TrainingExample(
            kind, domain_name, n, seed, index, part, tuple(messages), target, content
        )

    budget = Budget(time_s=time_s)
    if "plan" in tasks:
        plans, skipped_subs = _plan_examples(
            problem.name, task, n, digest, budget, heldout, plan_data
        )
        out.extend(example("plan", *row) for row in plans)
    if "decompose" in tasks:
        dec = AgendaDecomposer().decompose(task, task.init, task.goal, budget)
        if len(dec.subgoals) > 1:
            lines = [
                f"{i}. {' '.join(str(lit) for lit in sg)}"
                for i, sg in enumerate(dec.subgoals, start=1)
            ]
            prompt = decomposition_prompt(task, decomposition_example(task))
            asked = (ChatMessage("user", prompt),)
            out.append(example("decompose", 0, asked, "\n".join(lines), digest))
    if "formulate" in tasks:
        shot = formulation_example(domain.domain_pddl)
        messages = formulation_messages(
            domain.domain_pddl, problem.scene_text, problem.goal_text, shot
        )
        out.append(example("formulate", 0, messages, problem.problem_pddl.strip(), digest))
    return ProblemExamples(digest, tuple(out), Skipped(subproblems=skipped_subs))


def _plan_examples(
    name: str,
    task: Task,
    n: int,
    digest: str,
    budget: Budget,
    heldout: HoldsContent | None,
    plan_data: PlanData,
) -> tuple[list[tuple[int, tuple[ChatMessage, ...], str, str]], int]:
    """Return one problem's plan examples as (part, messages, target, content), and skips."""
    solved = list(enumerate(subproblems(task, budget, plan_data.subgoals)))
    if n <= _WHOLE_MAX_N:
        whole = _shortest(task, BreadthFirstSearch(max_states=_BFS_STATES), budget)
        if whole.status.solved and whole.plan is not None:
            solved.append((-1, (task, whole.plan)))
    rows: list[tuple[int, tuple[ChatMessage, ...], str, str]] = []
    skipped = 0
    for part, (sub, plan) in solved:
        tails = suffixes(sub, plan) if plan_data.suffixes else [(0, sub, plan)]
        for k, tail, rest in tails:
            whole_problem = part < 0 and k == 0
            tail_digest = (
                digest if whole_problem else content_hash(tail.domain_name, tail.init, tail.goal)
            )
            if heldout is not None and heldout.holds_content(tail_digest):
                skipped += 1  # parts keep their numbers: a gap shows what was left out
                continue
            what = "whole problem" if part < 0 else f"sub-problem {part}"
            target = _checked(tail, rest, f"{name} {what} suffix {k}")
            number = (part - k if part < 0 else part * SUFFIX_STRIDE + k) if k else part
            rows.append((number, _plan_messages(tail, plan_data.prompt), target, tail_digest))
    return rows, skipped


def _plan_messages(task: Task, prompt: str = POLICY_PROMPT) -> tuple[ChatMessage, ...]:
    return plan_prompt(task, (), version=prompt)


def _parsed_domain(name: str) -> Any:
    """Parse a benchmark domain (about a millisecond: no cache, so no module state)."""
    from nsplan.pddl import parse_domain

    return parse_domain(get_domain(name).domain_pddl)


#: One problem to make examples of: domain, size, seed, index, tasks.
Item = tuple[str, int, int, int, tuple[str, ...]]


def training_items(
    problems: Mapping[str, int],
    ns: Sequence[int],
    secondary: int,
    *,
    seed: int = TRAIN_SEED_BASE,
) -> list[Item]:
    """List the problems of a training set, in the order their examples are written.

    Per domain (in the given order), ``problems[domain]`` problems per size for the plan
    task; then ``secondary`` problems per domain and size for the decomposition and
    formulation tasks. Problem ``k`` is index ``k % 100`` of seed ``seed + k // 100``, so a
    larger count extends a smaller one without changing it.
    """
    if seed < TRAIN_SEED_BASE:
        raise ConfigError(
            f"training seeds start at {TRAIN_SEED_BASE} (seed 0 is the sweep's and the "
            f"evaluation's), got {seed}"
        )
    for name in problems:
        get_domain(name)  # an unknown name is a clear error before any work
    items: list[Item] = []
    for name, count in problems.items():
        for k in range(count):
            items.extend((name, n, seed + k // 100, k % 100, ("plan",)) for n in ns)
    for k in range(secondary):
        for name in problems:
            items.extend(
                (name, n, seed + k // 100, k % 100, ("decompose", "formulate")) for n in ns
            )
    return items


def _examples_of(
    item: Item, heldout: HoldsContent | None, plan_data: PlanData = V1_DATA
) -> ProblemExamples:
    name, n, seed, index, tasks = item
    return problem_examples(name, n, seed, index, tasks, heldout=heldout, plan_data=plan_data)


def generate_problem_examples(
    items: Sequence[Item],
    heldout: HoldsContent | None,
    jobs: int = 1,
    plan_data: PlanData = V1_DATA,
) -> Iterator[ProblemExamples]:
    """Yield each item's examples and skips, in item order, made by ``jobs`` processes.

    Plan examples whose content an earlier one had are dropped when the recipe dedupes
    (``PlanData.dedupe``: every recipe but v1's).
    """
    made = _generate(items, heldout, jobs, plan_data)
    if plan_data.dedupe:
        made = (item for item, _ in unique_plans(made))
    yield from made


def _generate(
    items: Sequence[Item], heldout: HoldsContent | None, jobs: int, plan_data: PlanData
) -> Iterator[ProblemExamples]:
    if jobs <= 1:
        for item in items:
            yield _examples_of(item, heldout, plan_data)
        return
    import functools
    import multiprocessing

    work = functools.partial(_examples_of, heldout=heldout, plan_data=plan_data)
    with multiprocessing.get_context("spawn").Pool(jobs) as pool:
        yield from pool.imap(work, items, chunksize=1)


def generate_examples(
    items: Sequence[Item],
    heldout: HoldsContent | None,
    jobs: int = 1,
    plan_data: PlanData = V1_DATA,
) -> Iterator[TrainingExample]:
    """Yield the examples of ``items`` in item order (``generate_problem_examples``)."""
    for made in generate_problem_examples(items, heldout, jobs, plan_data):
        yield from made.examples
