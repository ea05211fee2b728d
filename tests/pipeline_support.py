"""Shared helpers for the pipeline tests: tasks from the generators and a scripted model."""

from __future__ import annotations

from collections.abc import Sequence

from nsplan.domains import get_domain
from nsplan.llm import Completion, FinishReason, LLMRequest, ModelIdentity, ModelInfo, Sample, Usage
from nsplan.model import Task
from nsplan.pddl import parse_task


def generated(domain: str, n: int, seed: int = 11, index: int = 0) -> Task:
    """Return generated problem ``index`` of ``domain`` at size ``n`` as a task."""
    dom = get_domain(domain)
    return parse_task(dom.domain_pddl, dom.generate(n, seed, index).problem_pddl)


class ScriptedModel:
    """A deterministic model that answers the k-th call with the k-th scripted text.

    For a stage's logic only (malformed answers included); never a stand-in for a result.
    """

    def __init__(self, answers: Sequence[str]) -> None:
        self.answers = list(answers)
        self.requests: list[LLMRequest] = []

    @property
    def identity(self) -> ModelIdentity:
        return ModelIdentity("scripted", "scripted")

    def complete(self, request: LLMRequest) -> Completion:
        self.requests.append(request)
        text = self.answers[min(len(self.requests) - 1, len(self.answers) - 1)]
        usage = Usage(prompt_tokens=10, completion_tokens=len(text.split()), wall_time_s=0.0)
        sample = Sample(0, text, (), FinishReason.STOP, usage)
        return Completion((sample,), usage, "scripted")

    def info(self) -> ModelInfo:
        return ModelInfo("scripted", "scripted", None, False, False)

    def close(self) -> None:
        pass
