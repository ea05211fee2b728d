"""Benchmark tasks with valid plans, and a scripted model, for the robot-program tests."""

from __future__ import annotations

from dataclasses import dataclass, field

from nsplan.domains import get_domain
from nsplan.llm import Completion, LLMRequest, ModelIdentity, ModelInfo, Sample, Usage
from nsplan.llm.types import FinishReason
from nsplan.model import Plan, Task
from nsplan.pddl import parse_task


def benchmark(name: str, n: int = 3, seed: int = 0) -> tuple[Task, Plan]:
    """Return a generated problem of domain ``name`` and its (valid) witness plan."""
    domain = get_domain(name)
    problem = domain.generate(n=n, seed=seed)
    task = parse_task(domain.domain_pddl, problem.problem_pddl)
    return task, Plan.of(domain.witness_plan(problem))


@dataclass
class ScriptedModel:
    """A model that answers every request with a fixed text (for the translator's logic)."""

    answer: str
    requests: list[LLMRequest] = field(default_factory=list)

    @property
    def identity(self) -> ModelIdentity:
        return ModelIdentity("scripted", "scripted")

    def complete(self, request: LLMRequest) -> Completion:
        self.requests.append(request)
        sample = Sample(0, self.answer, (), FinishReason.STOP)
        return Completion((sample,), Usage(), "scripted")

    def info(self) -> ModelInfo:
        return ModelInfo("scripted", "scripted", 2048, False, False)

    def close(self) -> None:
        pass
