"""A wrapper that puts one run's deadline and progress callback on every model call.

The command line knows the run's time limit and owns the terminal, but the calls are made deep
inside planners and decomposers that take a model and nothing else: wrapping the model once
reaches every one of them without a parameter threaded through each layer.
"""

from __future__ import annotations

from dataclasses import replace

from nsplan.llm.backend import LanguageModel, ModelWrapper
from nsplan.llm.types import (
    Completion,
    Deadline,
    LLMRequest,
    ProgressCallback,
)

__all__ = ["WatchedModel"]


class WatchedModel(ModelWrapper):
    """A LanguageModel whose requests get ``deadline`` and ``progress`` unless they have them.

    A request's own deadline is kept when it is earlier (a stage may have a tighter one); its
    own progress callback is kept as it is. ``deadline`` may be set again between runs (a
    sweep worker runs one item after another with one model).
    """

    def __init__(
        self,
        model: LanguageModel,
        *,
        deadline: Deadline | None = None,
        progress: ProgressCallback | None = None,
    ) -> None:
        super().__init__(model)
        self._deadline = deadline
        self._progress = progress

    @property
    def deadline(self) -> Deadline | None:
        """Return the run's deadline (None: no limit)."""
        return self._deadline

    @deadline.setter
    def deadline(self, value: Deadline | None) -> None:
        self._deadline = value

    def complete(self, request: LLMRequest) -> Completion:
        """Forward the request with the run's deadline and progress callback added."""
        deadline = request.deadline
        if self._deadline is not None:
            deadline = self._deadline.earlier(deadline)
        progress = request.progress if request.progress is not None else self._progress
        if deadline is not request.deadline or progress is not request.progress:
            request = replace(request, deadline=deadline, progress=progress)
        return self._model.complete(request)
