"""Helpers for the MCTS tests: generated sub-problems, in-context examples, a scripted model.

Sub-problems come from a generated problem's witness plan (a valid plan built by the
generator, checked here by the validator): the state after ``start`` steps, and as subgoal the
atoms the next ``length`` steps add that still hold at the end. Such a sub-problem is
solvable by construction, like the subgoals of an agenda-style decomposition.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from nsplan.domains import get_domain
from nsplan.llm import (
    Completion,
    FinishReason,
    LLMRequest,
    ModelIdentity,
    ModelInfo,
    Sample,
    Token,
    Usage,
)
from nsplan.mcts import PlanExample
from nsplan.model import Literal, Plan, Task, validate
from nsplan.pddl import parse_task


def generated(domain: str, n: int, seed: int = 0, index: int = 0) -> tuple[Task, Plan]:
    """Return a generated problem's task and its validated witness plan."""
    d = get_domain(domain)
    problem = d.generate(n=n, seed=seed, index=index)
    task = parse_task(d.domain_pddl, problem.problem_pddl)
    plan = Plan.of(d.witness(problem))
    assert validate(task, plan).valid
    return task, plan


def segment(task: Task, plan: Plan, start: int, length: int) -> tuple[Task, Plan]:
    """Return the sub-problem solved by ``plan.steps[start:start+length]`` and that segment."""
    state = task.init
    for step in plan.steps[:start]:
        state = task.ground(step.name, step.args).apply(state)
    first = state
    steps = plan.steps[start : start + length]
    for step in steps:
        state = task.ground(step.name, step.args).apply(state)
    goal = tuple(Literal(a) for a in sorted(state - first))
    sub = task.with_problem(init=first, goal=goal, name=f"{task.name}-seg{start}")
    return sub, Plan(steps)


def examples(domain: str, n: int, *, count: int = 2, length: int = 3) -> list[PlanExample]:
    """Return ``count`` in-context examples from another problem (seed 99) of ``domain``."""
    task, plan = generated(domain, n, seed=99)
    out = []
    for k in range(count):
        sub, seg = segment(task, plan, k * length, length)
        out.append(PlanExample(sub.init, sub.goal, seg))
    return out


def sample(index: int, text: str, logprob: Callable[[str], float] | float = -0.5) -> Sample:
    """Build a sample whose tokens are its characters, each with a given log-probability."""
    tokens = tuple(
        Token(ch, logprob(ch) if callable(logprob) else logprob, i) for i, ch in enumerate(text)
    )
    return Sample(index, text, tokens, FinishReason.STOP)


class ScriptedModel:
    """A LanguageModel that answers every call with the next scripted list of sample texts.

    For testing a stage's logic only: results with it are never reported as model results.
    """

    def __init__(self, rounds: Sequence[Sequence[str]], logprob: float = -0.5) -> None:
        self.rounds = [list(r) for r in rounds]
        self.requests: list[LLMRequest] = []
        self.logprob = logprob

    @property
    def identity(self) -> ModelIdentity:
        return ModelIdentity("scripted", "scripted")

    def complete(self, request: LLMRequest) -> Completion:
        self.requests.append(request)
        texts = self.rounds[min(len(self.requests) - 1, len(self.rounds) - 1)]
        samples = tuple(
            sample(request.first_sample + i, texts[i % len(texts)], self.logprob)
            for i in range(request.n)
        )
        return Completion(samples, Usage(10, 5 * request.n, 0.01), "scripted")

    def info(self) -> ModelInfo:
        return ModelInfo("scripted", "scripted", 4096, True, True)

    def close(self) -> None:
        pass
