"""Plan sampling: the model as policy (L-Policy), and each sampled action's weight.

The paper (sec. IV-B.1) prompts with the domain and a few in-context planning examples and
lets the model write ``n_s`` plans for the sub-problem; an action's *weight* is the sum of the
log-probabilities of the tokens that spell it. Here:

- all ``n_s`` plans come from one ``LLMRequest(n=n_s)``, so a backend that can batch does
  (the OpenAI-compatible backend asks for ``n``; the embedded one draws them one by one);
- a line is parsed leniently (numbering, bullets, extra prose around one ``(...)`` group, a
  bare ``name arg ...`` line whose first word is a schema name, any case) into one step;
- the weight of a step is ``nsplan.llm.span_logprob`` over the characters of its ``(...)`` text, so
  numbering or prose on the line does not count against the action;
- when the backend returned no log-probabilities the weights are ``frequency_logweights``
  (log of the share of samples that propose the action) and ``weights`` says "frequency".

Log-probabilities under a grammar: llama.cpp (embedded, and its HTTP server) reports the
model's probabilities *before* the grammar mask and before temperature. Measured with the
embedded SmolLM2: a ``(`` that the grammar forces (the only legal first token) is reported
at log-probability -9.06, and the same -9.06 at temperature 0.3 and at 1.5. The weight
therefore measures how much the unconstrained model believes the action, which is what the
paper's weight means; it is not the probability of the constrained sampler. (Under a
grammar a small model also spells actions in odd, short tokens, so weights are lower than
without it; they stay comparable within one tree, which is all the rollout needs.)
"""

from __future__ import annotations

import math
import re
from bisect import bisect_left
from collections.abc import Sequence
from dataclasses import dataclass
from string import Template

from nsplan.llm import (
    ChatMessage,
    Completion,
    Fallback,
    FinishReason,
    LanguageModel,
    Sample,
    frequency_logweights,
)
from nsplan.model import Atom, Literal, Plan, PlanStep, Task, atom_str
from nsplan.model.schema import ActionSchema, AtomTemplate
from nsplan.prompts import prompt_text

__all__ = [
    "ACTION_GROUP",
    "PROMPT_VERSION",
    "PlanExample",
    "SampledPlan",
    "SampledStep",
    "adapter_prompt",
    "canonical_key",
    "domain_summary",
    "open_goal",
    "parse_samples",
    "plan_prompt",
]

#: The prompt file under ``nsplan/prompts/`` used for plan sampling.
PROMPT_VERSION = "plan_v1"

#: One "(name arg ...)" group anywhere in a text; names are PDDL identifiers. Step-wise
#: sampling (``nsplan.mcts.stepwise``) reads its lines with the same pattern.
ACTION_GROUP = re.compile(r"\(\s*([A-Za-z][\w-]*)((?:\s+[^()\s]+)*)\s*\)")
_PREFIX = re.compile(r"^\s*(?:(?:step\s*)?\d+\s*[.:)\-]\s*|[-*\u2022]\s+)", re.IGNORECASE)
_IGNORED = ("```", ";", "#")


@dataclass(frozen=True, slots=True)
class PlanExample:
    """One in-context planning example: a state, a goal, and a plan from that state to it."""

    state: frozenset[Atom]
    goal: tuple[Literal, ...]
    plan: Plan


@dataclass(frozen=True, slots=True)
class SampledStep:
    """One action line of a sample.

    ``step`` is None when the line looked like an action but could not be read as one (the
    tree drops it and the rest of its sample). ``weight`` is the action's log-probability
    weight (0.0 when there is no step). ``truncated`` marks the last line of a sample cut off
    by the token limit.
    """

    line: int
    text: str
    step: PlanStep | None
    weight: float
    truncated: bool = False


@dataclass(frozen=True, slots=True)
class SampledPlan:
    """One sampled plan: its action lines in order, and the sample it came from."""

    index: int
    steps: tuple[SampledStep, ...]
    finish_reason: FinishReason = FinishReason.STOP
    text: str = ""


def _params(schema: ActionSchema) -> str:
    return " ".join(f"{p.name} - {'|'.join(p.types)}" for p in schema.params)


def _template(t: AtomTemplate) -> str:
    return f"({t.predicate} {' '.join(t.terms)})" if t.terms else f"({t.predicate})"


def domain_summary(task: Task) -> str:
    """Describe the domain's actions compactly: parameters, preconditions and effects.

    Far shorter than the PDDL text (a 135M model has a small context), sorted by name so
    the prompt is the same on every run.
    """
    lines = []
    for name in sorted(task.schemas):
        s = task.schemas[name]
        pre = [_template(t) for t in s.pre_pos] + [f"(not {_template(t)})" for t in s.pre_neg]
        adds = " ".join(_template(t) for t in s.add) or "-"
        dels = " ".join(_template(t) for t in s.delete) or "-"
        extra = "\n  (and conditional effects)" if s.effects else ""
        lines.append(
            f"({name} {_params(s)})\n  requires: {' '.join(pre) or '-'}\n"
            f"  adds: {adds}\n  deletes: {dels}{extra}"
        )
    return "\n".join(lines)


def _facts(state: frozenset[Atom]) -> str:
    return " ".join(sorted(atom_str(a) for a in state))


def _natural(name: str) -> tuple[tuple[int, int | str], ...]:
    """Split a name into text and number runs, so ``b2`` sorts before ``b10``."""
    return tuple(
        (0, int(part)) if part.isdigit() else (1, part) for part in re.findall(r"\d+|\D+", name)
    )


def canonical_key(atom: Atom) -> tuple[object, ...]:
    """Order atoms by predicate, then arguments in natural order (``b2`` before ``b10``).

    The open-goal prompt (``plan_policy_v2``) lists facts and goal literals in this order: a
    pure function of the atoms, so the same state is the same text under every hash seed
    and however the state was reached; a predicate's facts stand together, so a small
    model reads one relation at a time; numbers in object names compare as numbers, as a
    reader counts them.
    """
    pred, args = atom
    return (pred, tuple(_natural(a) for a in args))


def open_goal(
    state: frozenset[Atom], goal: Sequence[Literal]
) -> tuple[tuple[Literal, ...], tuple[Literal, ...]]:
    """Split ``goal`` into (open, kept): the literals false in ``state``, and those true.

    Both in canonical order (``canonical_key``, positive before negative), each literal once.
    """
    ordered = sorted(set(goal), key=lambda lit: (canonical_key(lit.atom), not lit.positive))
    return (
        tuple(lit for lit in ordered if not lit.holds(state)),
        tuple(lit for lit in ordered if lit.holds(state)),
    )


def _canonical_facts(state: frozenset[Atom]) -> str:
    return " ".join(atom_str(a) for a in sorted(state, key=canonical_key))


def _goal(goal: Sequence[Literal]) -> str:
    return " ".join(str(lit) for lit in goal)


def plan_prompt(
    task: Task,
    examples: Sequence[PlanExample],
    *,
    feedback: Sequence[str] = (),
    version: str = PROMPT_VERSION,
) -> tuple[ChatMessage, ...]:
    """Build the plan-sampling prompt for ``task`` (its init is s_i, its goal the subgoal).

    ``feedback`` lines (e.g. actions that were inapplicable in an earlier round) are added
    after the task so that a re-sampling round can tell the model what went wrong. A prompt
    with ``$open`` (``plan_policy_v2``) states the open goal (``$open``, the subgoal literals
    false in the state) apart from the kept ones (``$kept``, true and to be kept), and lists
    the state in canonical order (``canonical_key``); older prompts render as they always did.
    """
    text = prompt_text(version)
    shots = []
    for i, ex in enumerate(examples, start=1):
        plan = "\n".join(str(s) for s in ex.plan.steps)
        shots.append(
            f"Example {i}\nState: {_facts(ex.state)}\nGoal: {_goal(ex.goal)}\nPlan:\n{plan}\n"
        )
    notes = ""
    if feedback:
        notes = "Earlier attempts failed here:\n" + "\n".join(feedback) + "\n"
    # A compact prompt (a tuned policy's, e.g. plan_policy_v1) names the domain instead of
    # describing it: the policy learned the domain's actions in training.
    compact = "$examples" not in text
    # An open-goal prompt (plan_policy_v2) splits the goal and lists the state canonically.
    split = "$open" in text
    opened, kept = open_goal(task.init, task.goal) if split else ((), ())
    body = Template(text).substitute(
        domain=task.domain.name if compact else domain_summary(task),
        examples="\n".join(shots) if shots else "(none)\n",
        state=_canonical_facts(task.init) if split else _facts(task.init),
        goal=_goal(task.goal),
        open=_goal(opened) or "(none)",
        kept=_goal(kept) or "(none)",
        feedback=notes,
    )
    return (ChatMessage("user", body),)


def adapter_prompt(model: LanguageModel) -> str | None:
    """Return the plan prompt a model wants (its adapter was trained on it), or None.

    A tuned policy (``nsplan.policy``) is sampled with the prompt it learned, and without the
    in-context examples the base model needs; the model's configuration says which
    (``ModelIdentity.plan_prompt``), and wrappers pass their model's identity on.
    """
    return model.identity.plan_prompt


def _parse_line(raw: str, schemas: frozenset[str]) -> tuple[str, PlanStep | None] | None:
    """Read one line: None if it is no action at all (prose, blank), else (text, step)."""
    line = raw.strip()
    if not line or line.startswith(_IGNORED):
        return None
    if line.count("(") != line.count(")"):  # nested, unclosed or cut off: not one action
        return line, None
    match = ACTION_GROUP.search(line)
    if match is not None:
        step = PlanStep(match.group(1).lower(), tuple(match.group(2).lower().split()))
        return match.group(0), step
    bare = _PREFIX.sub("", line).strip().lower().split()
    if bare and bare[0] in schemas:
        return line, PlanStep(bare[0], tuple(bare[1:]))
    if "(" in line:  # parentheses around something that is no action
        return line, None
    return None


def _span_weight(sample: Sample, starts: list[int], lo: int, hi: int) -> float:
    """Return ``span_logprob(sample, lo, hi)`` in O(log tokens + span tokens).

    Tokens tile the text in order, so the covering tokens are a contiguous run found by
    bisection; the overlap rule is ``nsplan.llm.span_tokens``'s (a test checks they agree).
    """
    tokens = sample.tokens
    first = max(bisect_left(starts, lo) - 1, 0)
    last = bisect_left(starts, hi)
    picked = []
    for t in tokens[first:last]:
        if (t.offset < hi and t.end > lo) if t.text else (lo <= t.offset < hi):
            picked.append(t.logprob)
    return math.fsum(picked)


def _locate(line_start: int, raw: str, text: str) -> tuple[int, int]:
    offset = raw.find(text)
    start = line_start + (offset if offset >= 0 else 0)
    return start, start + (len(text) if offset >= 0 else len(raw))


def parse_samples(task: Task, completion: Completion) -> tuple[tuple[SampledPlan, ...], str]:
    """Parse every sample into steps with weights; return them and the weight kind.

    The kind is "logprob" when every sample carried token log-probabilities, else
    "frequency" (and then every weight is a frequency log-weight, so weights stay comparable).
    Prose lines before and between actions are skipped; they are not actions the model
    proposed, so they neither weigh nor drop anything.
    """
    schemas = frozenset(task.schemas)
    use_logprobs = all(s.has_logprobs for s in completion.samples) and not any(
        Fallback.NO_LOGPROBS in s.fallbacks for s in completion.samples
    )
    parsed: list[list[tuple[int, str, PlanStep | None, int, int]]] = []
    for sample in completion.samples:
        rows: list[tuple[int, str, PlanStep | None, int, int]] = []
        pos = 0
        for number, raw in enumerate(sample.text.split("\n")):
            start = pos
            pos += len(raw) + 1
            found = _parse_line(raw, schemas)
            if found is None:
                continue
            text, step = found
            lo, hi = _locate(start, raw, text)
            rows.append((number, text, step, lo, hi))
        parsed.append(rows)
    freq: dict[str, float] = {}
    if not use_logprobs:
        freq = frequency_logweights(
            completion.samples,
            extract=lambda t: [
                str(f[1]) for f in (_parse_line(r, schemas) for r in t.split("\n")) if f and f[1]
            ],
        )
    plans = []
    for sample, rows in zip(completion.samples, parsed, strict=True):
        starts = [t.offset for t in sample.tokens]
        steps = []
        for k, (number, text, step, lo, hi) in enumerate(rows):
            weight = 0.0
            if step is not None:
                weight = (
                    _span_weight(sample, starts, lo, hi)
                    if use_logprobs
                    else freq.get(str(step), 0.0)
                )
            last = k == len(rows) - 1
            # A sample stopped by its token limit or its deadline may end mid-action.
            stopped = sample.finish_reason in (FinishReason.LENGTH, FinishReason.TIME)
            cut = last and stopped and not text.endswith(")")
            steps.append(SampledStep(number, text, None if cut else step, weight, cut))
        plans.append(SampledPlan(sample.index, tuple(steps), sample.finish_reason, sample.text))
    return tuple(plans), "logprob" if use_logprobs else "frequency"
