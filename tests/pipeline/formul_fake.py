"""A scripted language model for the formulation and CoT tests: deterministic, recorded.

It answers from a list (one answer per call, in order; the last one repeats) or from a
function of the request, records every request it got, and can pretend to honour grammars
or not and to overflow its context on chosen calls. It stands in for a model only to test a
stage's logic, never as a result.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from nsplan.errors import ContextOverflowError
from nsplan.llm import (
    Completion,
    Fallback,
    FinishReason,
    LLMRequest,
    ModelIdentity,
    ModelInfo,
    Sample,
    Usage,
)


class ScriptedModel:
    """Answer requests with scripted texts; ``requests`` keeps what was asked."""

    def __init__(
        self,
        answers: Sequence[str] | Callable[[LLMRequest], str],
        *,
        grammar: bool = True,
        overflow_calls: Sequence[int] = (),
        truncate: bool = False,
    ) -> None:
        self._answers = answers
        self._grammar = grammar
        self._overflow = set(overflow_calls)
        self._truncate = truncate
        self.requests: list[LLMRequest] = []

    @property
    def identity(self) -> ModelIdentity:
        return ModelIdentity("scripted", "scripted-1")

    def info(self) -> ModelInfo:
        return ModelInfo("scripted", "scripted-1", 4096, False, False, multimodal=True)

    def close(self) -> None:
        pass

    def complete(self, request: LLMRequest) -> Completion:
        call = len(self.requests)
        self.requests.append(request)
        if call in self._overflow:
            raise ContextOverflowError("scripted overflow")
        if callable(self._answers):
            text = self._answers(request)
        else:
            text = self._answers[min(call, len(self._answers) - 1)]
        finish = FinishReason.STOP
        words = text.split(" ")
        if len(words) > request.max_tokens:
            text, finish = " ".join(words[: request.max_tokens]), FinishReason.LENGTH
        fallbacks: tuple[Fallback, ...] = ()
        if request.grammar is not None and not self._grammar:
            fallbacks = (Fallback.NO_GRAMMAR,)
        usage = Usage(len(str(request.messages).split()), len(words), 0.001)
        sample = Sample(0, text, (), finish, usage, fallbacks + (Fallback.NO_LOGPROBS,))
        return Completion((sample,), usage, "scripted-1", sample.fallbacks)
