"""Step-wise plan sampling (``constrain="applicable"``): one model call per plan line.

Beyond the paper, which samples whole plans and checks preconditions afterwards (a small
model's first inapplicable action drops the rest of its sample). Here each line is its own
request whose grammar (``nsplan.grammars.step_grammar``) offers only the ground actions
applicable in the state the sample's earlier lines reached, so every sampled action is
applicable by construction; the tree still checks each one (``nsplan.mcts.tree``).

- The prompt is the one-shot sampling prompt; the lines so far are a trailing assistant
  message that the model continues (llama.cpp's assistant prefill: the chat template is
  applied to the user turn and the assistant text is appended, so a step sees exactly what
  the one-shot sample saw at that point). The prefix only grows, so llama.cpp's prompt cache
  (``cache_prompt``) re-reads only the newest line: measured with the embedded SmolLM2, a
  445-token prompt is read in full once and every later step reuses 444+ cached tokens.
  llama.cpp returns the prefill in the reply's text; it is stripped here (a backend that
  returns only the continuation is read the same way).
- A sample ends when its subgoal holds, when the model ends its turn instead of writing a
  line (the empty continuation is the end marker; the first line cannot be empty, and under
  ``constrain="applicable-to-goal"`` no line can: the sample goes on, and once a sample of
  the round has reached the subgoal in ``k`` lines the later ones stop at ``2k + 2``), when no
  action applies, at ``max_steps`` lines, when its completion tokens reach ``max_tokens``
  (the one-shot mode's per-sample limit) or at the deadline. ``StepTally.ends`` counts them.
- An action's weight is the summed log-probability of the tokens spelling its ``(...)``
  text, as in one-shot sampling (llama.cpp reports them before the grammar mask). Without
  log-probabilities every weight is a frequency log-weight (share of samples proposing it).
- Seeds: step ``k`` of sample ``i`` of a round is drawn with its own seed, derived from the
  round's seed and ``k`` (the request's sample index is ``i``), so two steps never reuse one
  random draw. At temperature 0 a step is asked once per prefix and the answer reused, as
  the embedded backend reuses one greedy sample for every index.
"""

from __future__ import annotations

import hashlib
import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from nsplan.grammars import action_text, step_grammar
from nsplan.llm import (
    ChatMessage,
    Deadline,
    Fallback,
    FinishReason,
    LanguageModel,
    LLMRequest,
    span_logprob,
)
from nsplan.mcts.sampling import ACTION_GROUP, SampledPlan, SampledStep
from nsplan.model import GroundAction, PlanStep, State, Task

__all__ = ["END_REASONS", "STEPWISE_MODES", "StepTally", "sample_stepwise"]

#: The ``constrain`` modes sampled here: ``applicable`` lets the model end its plan after any
#: line, ``applicable-to-goal`` only once the subgoal holds (both beyond the paper).
STEPWISE_MODES = ("applicable", "applicable-to-goal")

#: Why a step-wise sample ended (the keys of ``StepTally.ends``).
END_REASONS = ("goal", "end-marker", "dead-end", "step-cap", "token-cap", "deadline", "off-grammar")


@dataclass(slots=True)
class StepTally:
    """What the step calls of one ``solve`` cost, and how their samples ended.

    ``first_s`` is the model time of the calls with no prefix (the whole prompt is read);
    ``later_s`` that of the calls that continue a prefix (the prompt cache should make them
    cheap). ``memo_hits`` counts steps answered from an earlier identical greedy step.
    ``grammar_dropped`` is set when the backend could not apply a step grammar.
    """

    calls: int = 0
    prompt_tokens: int = 0
    completion_tokens: int = 0
    first_calls: int = 0
    first_s: float = 0.0
    later_s: float = 0.0
    memo_hits: int = 0
    grammar_dropped: bool = False
    logprobs: bool = True
    ends: Counter[str] = field(default_factory=Counter)

    def stats(self) -> dict[str, int | float]:
        """Return the planner's ``step_*`` stats."""
        return {
            "step_calls": self.calls,
            "step_prompt_tokens": self.prompt_tokens,
            "step_completion_tokens": self.completion_tokens,
        }

    def to_record(self) -> dict[str, Any]:
        """Return a JSON-able form for ``details["stepwise"]``."""
        later = self.calls - self.first_calls
        return self.stats() | {
            "first_calls": self.first_calls,
            "first_call_mean_s": self.first_s / self.first_calls if self.first_calls else None,
            "later_calls": later,
            "later_call_mean_s": self.later_s / later if later else None,
            "memo_hits": self.memo_hits,
            "ends": {r: self.ends.get(r, 0) for r in END_REASONS},
        }


@dataclass(frozen=True, slots=True)
class _Step:
    """One step's answer: the line's text (None for the end marker) and its weight."""

    text: str | None
    weight: float
    finish: FinishReason
    tokens: int


@dataclass(frozen=True, slots=True)
class StepRequest:
    """The sampling options the step calls share (one round's)."""

    messages: tuple[ChatMessage, ...]
    n: int
    temperature: float
    seed: int
    max_steps: int
    max_tokens: int
    deadline: Deadline | None
    #: False (``applicable-to-goal``): no end marker before the subgoal holds.
    may_end: bool = True


def _step_seed(seed: int, step: int) -> int:
    digest = hashlib.sha256(f"nsplan-step:{seed}:{step}".encode()).digest()
    return int.from_bytes(digest[:4], "big") & 0x7FFFFFFF


def _ask(
    model: LanguageModel,
    spec: StepRequest,
    index: int,
    lines: Sequence[str],
    offered: Sequence[GroundAction],
    tally: StepTally,
) -> _Step:
    """Ask for line ``len(lines)`` of sample ``index``; read the new line out of the reply."""
    prefix = "\n".join(lines)
    longest = max(len(action_text(a)) for a in offered)
    request = LLMRequest(
        messages=spec.messages + ((ChatMessage("assistant", prefix),) if prefix else ()),
        first_sample=index,
        temperature=spec.temperature,
        seed=_step_seed(spec.seed, len(lines)),
        max_tokens=longest + 4,  # every token spells at least one character (ASCII actions)
        grammar=step_grammar(offered, first=not lines, may_end=spec.may_end),
        deadline=spec.deadline,
    )
    completion = model.complete(request)
    sample = completion.samples[0]
    tally.calls += 1
    tally.prompt_tokens += completion.usage.prompt_tokens
    tally.completion_tokens += completion.usage.completion_tokens
    if lines:
        tally.later_s += completion.usage.wall_time_s
    else:
        tally.first_calls += 1
        tally.first_s += completion.usage.wall_time_s
    if Fallback.NO_GRAMMAR in completion.fallbacks:
        tally.grammar_dropped = True
    if not sample.has_logprobs or Fallback.NO_LOGPROBS in sample.fallbacks:
        tally.logprobs = False
    start = len(prefix) if prefix and sample.text.startswith(prefix) else 0
    match = ACTION_GROUP.search(sample.text, start)
    used = completion.usage.completion_tokens
    if match is None:
        return _Step(None, 0.0, sample.finish_reason, used)
    weight = span_logprob(sample, match.start(), match.end()) if tally.logprobs else 0.0
    return _Step(match.group(0), weight, sample.finish_reason, used)


def _one_sample(
    model: LanguageModel,
    task: Task,
    spec: StepRequest,
    index: int,
    memo: dict[tuple[str, ...], _Step] | None,
    tally: StepTally,
    max_steps: int,
) -> SampledPlan:
    """Draw sample ``index`` line by line from ``task.init``; every line is applicable."""
    state: State = task.init
    lines: list[str] = []
    steps: list[SampledStep] = []
    used = 0
    end, finish = "step-cap", FinishReason.LENGTH
    while len(lines) < max_steps:
        offered = sorted((a for a in task.ground_all() if a.applicable(state)), key=str)
        if task.is_goal(state) or not offered:
            end, finish = ("goal" if task.is_goal(state) else "dead-end"), FinishReason.STOP
            break
        if spec.deadline is not None and spec.deadline.passed():
            end, finish = "deadline", FinishReason.TIME
            break
        key = tuple(lines)
        step = memo.get(key) if memo is not None else None
        if step is None:
            step = _ask(model, spec, index, lines, offered, tally)
            if memo is not None and step.finish is not FinishReason.TIME:
                memo[key] = step
        else:
            tally.memo_hits += 1
        used += step.tokens
        if step.text is None:
            timed = step.finish is FinishReason.TIME
            end, finish = ("deadline" if timed else "end-marker"), step.finish
            break
        by_text = {action_text(a): a for a in offered}
        action = by_text.get(step.text.lower())
        words = step.text[1:-1].lower().split()
        steps.append(
            SampledStep(len(lines), step.text, PlanStep(words[0], tuple(words[1:])), step.weight)
        )
        if action is None:  # only without the grammar: the tree drops it
            end, finish = "off-grammar", step.finish
            break
        lines.append(step.text)
        state = action.apply_unchecked(state)
        if used >= spec.max_tokens:
            end, finish = "token-cap", FinishReason.LENGTH
            break
    else:
        if task.is_goal(state):
            end, finish = "goal", FinishReason.STOP
    tally.ends[end] += 1
    return SampledPlan(index, tuple(steps), finish, "\n".join(lines))


def sample_stepwise(
    model: LanguageModel, task: Task, spec: StepRequest, first_index: int, tally: StepTally
) -> tuple[SampledPlan, ...]:
    """Draw ``spec.n`` plans step by step (see the module docstring); indices from ``first_index``.

    Without log-probabilities (``tally.logprobs`` False) each weight is replaced by the log
    of the share of these samples that propose the action, as one-shot sampling does.
    """
    memo: dict[tuple[str, ...], _Step] | None = {} if spec.temperature == 0.0 else None
    plans: list[SampledPlan] = []
    cap = spec.max_steps
    for i in range(spec.n):
        before = tally.ends["goal"]
        plans.append(_one_sample(model, task, spec, first_index + i, memo, tally, cap))
        if not spec.may_end and tally.ends["goal"] > before:
            cap = min(cap, 2 * len(plans[-1].steps) + 2)
    if tally.logprobs:
        return tuple(plans)
    counts = Counter(t for p in plans for t in {s.text for s in p.steps})
    freq = {t: math.log(c / len(plans)) for t, c in counts.items()}
    return tuple(
        SampledPlan(
            p.index,
            tuple(SampledStep(s.line, s.text, s.step, freq[s.text], s.truncated) for s in p.steps),
            p.finish_reason,
            p.text,
        )
        for p in plans
    )
