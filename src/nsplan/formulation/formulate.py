"""Stage 1, planning formulation: a scene and a goal in words become problem PDDL.

The model gets the domain PDDL, a one-shot example (scene, goal and their problem PDDL), the
scene and the goal, and answers with a problem. The answer is cut out of whatever the model
wrapped it in, parsed and checked against the domain with ``nsplan.pddl.parse_task`` (which
names undeclared objects, predicates and types and wrong arities), and then checked for a
goal that is not already true (a model that copies the initial state into the goal wrote a
problem that parses but says nothing). Any error goes back to the model, which sees its own
answer and the error, for up to ``repair_rounds`` more tries. A problem that still does not
check is a failed stage (``ok=False`` with every error kept), never an exception.

With an image and a multimodal model the scene description comes first from the paper's
question ("What objects are on the table? ..."); the description (and any scene text given
too) is then the scene. With ``constrain`` the answer is grammar-constrained
(``nsplan.grammars.problem``) when the backend honours grammars; ``grammar_used`` says whether
it did. Readings chosen where the paper is silent: answers are greedy (temperature 0, so a
run is reproducible and the repair prompt, not chance, changes the next answer); a repair
round resends the first prompt, the previous answer and the errors, not a growing history,
so that prompts stay within a small model's context; comments are stripped from the domain
in the prompt for the same reason.

A ``deadline`` bounds the whole stage: every model call carries it (the backend stops
generating when it passes), no round starts after it, and a stage that runs out of time is a
failed stage with ``time_limit_reached`` set and an error saying so ("time limit of 30 s
reached after 312 tokens"), never an exception. ``progress`` is handed to each model call for
a display (the command line draws it; this module never prints).
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass, field, replace
from typing import Any

from nsplan.errors import ConfigError, ContextOverflowError, NsplanError, PDDLError
from nsplan.formulation.examples import (
    FormulationExample,
    formulation_example,
    synthetic_example,
)
from nsplan.formulation.score import FormulationScore, formulation_accuracy
from nsplan.grammars.problem import candidate_objects, domain_signature, problem_grammar
from nsplan.llm import request_key
from nsplan.llm.accounting import UsageLedger
from nsplan.llm.backend import LanguageModel
from nsplan.llm.types import (
    ChatMessage,
    Deadline,
    Fallback,
    Image,
    LLMRequest,
    ProgressCallback,
)
from nsplan.model.domain import Domain
from nsplan.model.task import Task
from nsplan.prompts import load_prompt, without_comments

__all__ = [
    "FormulationAttempt",
    "FormulationExample",
    "FormulationResult",
    "FormulationScore",
    "check_problem",
    "extract_problem",
    "formulate",
    "formulation_accuracy",
    "formulation_messages",
    "formulation_example",
    "synthetic_example",
]

#: The ledger stage names this module books model calls to.
STAGE = "formulation"
SCENE_STAGE = "formulation-scene"


@dataclass(frozen=True, slots=True)
class FormulationAttempt:
    """One model call of the stage: what was asked (by cache key), what came back, verdict."""

    round: int
    kind: str  # "scene" (image description) or "problem"
    request_key: str
    answer: str
    finish_reason: str
    grammar: bool
    error: str | None
    prompt_tokens: int = 0
    completion_tokens: int = 0
    wall_time_s: float = 0.0

    def to_record(self) -> dict[str, Any]:
        """Return a JSON-able form."""
        return {
            "round": self.round,
            "kind": self.kind,
            "request_key": self.request_key,
            "answer": self.answer,
            "finish_reason": self.finish_reason,
            "grammar": self.grammar,
            "error": self.error,
            "prompt_tokens": self.prompt_tokens,
            "completion_tokens": self.completion_tokens,
            "wall_time_s": self.wall_time_s,
        }


@dataclass(frozen=True, slots=True)
class FormulationResult:
    """The outcome of the stage.

    ``rounds`` counts problem-writing calls (1 = right first time). ``errors`` has one entry
    per failed round, in order. ``problem_pddl`` is the last answer's problem text (the
    checked problem when ``ok``; empty when no answer held one). ``grammar_used`` is True when
    every problem call was sent with a grammar that the backend applied.
    ``time_limit_reached`` is True when the deadline ended the stage (the last error says so).
    """

    ok: bool
    task: Task | None
    problem_pddl: str
    rounds: int
    errors: tuple[str, ...]
    attempts: tuple[FormulationAttempt, ...]
    grammar_used: bool
    scene: str
    example_source: str
    prompt_version: str
    wall_time_s: float = 0.0
    notes: tuple[str, ...] = field(default=())
    time_limit_reached: bool = False

    @property
    def completion_tokens(self) -> int:
        """Return the tokens the model generated in this stage (all calls)."""
        return sum(a.completion_tokens for a in self.attempts)

    @property
    def failure_reason(self) -> str | None:
        """Return the last error when the stage failed, else None."""
        return None if self.ok else (self.errors[-1] if self.errors else "no answer")

    def to_record(self) -> dict[str, Any]:
        """Return a JSON-able form for traces."""
        return {
            "ok": self.ok,
            "problem_pddl": self.problem_pddl,
            "rounds": self.rounds,
            "errors": list(self.errors),
            "failure_reason": self.failure_reason,
            "attempts": [a.to_record() for a in self.attempts],
            "grammar_used": self.grammar_used,
            "scene": self.scene,
            "example_source": self.example_source,
            "prompt_version": self.prompt_version,
            "wall_time_s": self.wall_time_s,
            "notes": list(self.notes),
            "time_limit_reached": self.time_limit_reached,
        }


_DEFINE = re.compile(r"\(\s*define\b", re.IGNORECASE)


def extract_problem(answer: str) -> tuple[str | None, str | None]:
    """Cut the ``(define ...)`` form out of an answer: ``(text, None)`` or ``(None, error)``.

    Code fences and prose around it are dropped. An answer that ends before its parentheses
    close is reported as truncated, with how many are open.
    """
    if not answer.strip():
        return None, "the answer is empty"
    m = _DEFINE.search(answer)
    if m is None:
        return None, "the answer contains no problem: expected (define (problem NAME) ...)"
    depth = 0
    in_comment = False
    for i in range(m.start(), len(answer)):
        ch = answer[i]
        if in_comment:
            in_comment = ch != "\n"
        elif ch == ";":
            in_comment = True
        elif ch == "(":
            depth += 1
        elif ch == ")":
            depth -= 1
            if depth == 0:
                return answer[m.start() : i + 1], None
    return (
        None,
        f"the answer is truncated: {depth} parenthes{'i' if depth == 1 else 'e'}s left open",
    )


def check_problem(domain: Domain, problem_text: str) -> tuple[Task | None, str | None]:
    """Parse and check a problem against the domain: ``(task, None)`` or ``(None, error)``."""
    from nsplan.pddl import parse_problem

    try:
        task = parse_problem(domain, problem_text)
    except PDDLError as exc:
        return None, exc.message if hasattr(exc, "message") else str(exc)
    if not task.goal:
        return None, "the goal is empty: write the goal as (:goal (and FACT ...))"
    if task.is_goal(task.init):
        return (
            None,
            "the goal already holds in the initial state: the goal must say what should change",
        )
    return task, None


def _example_objects(example: FormulationExample | None) -> dict[str, str]:
    return dict(example.objects) if example is not None else {}


def formulation_messages(
    domain_text: str, scene: str, goal: str, example: FormulationExample | None
) -> tuple[ChatMessage, ...]:
    """Return the first formulation request's messages (also the policy's training prompt)."""
    prompt = load_prompt("formulation")
    example_text = ""
    if example is not None:
        example_text = prompt.fill(
            "example", scene=example.scene, goal=example.goal, problem=example.problem_pddl.strip()
        )
    return (
        ChatMessage("system", prompt.fill("system")),
        ChatMessage(
            "user",
            prompt.fill(
                "user",
                domain=without_comments(domain_text),
                example=example_text,
                scene=scene.strip(),
                goal=goal.strip(),
            ),
        ),
    )


def formulate(
    domain_text: str,
    scene: str,
    goal: str,
    model: LanguageModel,
    *,
    image: Image | None = None,
    example: FormulationExample | None = None,
    repair_rounds: int = 3,
    constrain: bool = True,
    ledger: UsageLedger | None = None,
    seed: int = 0,
    max_tokens: int | None = None,
    use_example: bool = True,
    deadline: Deadline | None = None,
    progress: ProgressCallback | None = None,
) -> FormulationResult:
    """Write, check and repair a problem PDDL for ``scene`` and ``goal`` (module docstring).

    ``example`` None picks the shipped example of a benchmark domain or a synthetic one
    (``use_example=False``: no example at all). ``max_tokens`` defaults to twice the
    example problem's length in characters over three (at least 384). Raises only on bad
    input (a domain that does not parse, no scene at all) and on model failures that are not
    the answer's fault (unreachable server); a context overflow and the ``deadline``
    (``Deadline.after(30)``) end the stage cleanly.
    """
    if repair_rounds < 0:
        raise ConfigError(f"repair_rounds must be >= 0, not {repair_rounds}")
    start = time.perf_counter()
    from nsplan.pddl import parse_domain

    domain = parse_domain(domain_text)  # once: every candidate problem is checked against it
    signature = domain_signature(domain)
    prompt = load_prompt("formulation")
    if example is None and use_example:
        example = formulation_example(domain)
    if not use_example:
        example = None
    notes: list[str] = []
    attempts: list[FormulationAttempt] = []
    problem_model = ledger.meter(model, STAGE) if ledger is not None else model

    if image is not None:
        question = prompt.section("scene-question").strip()
        described = _describe(model, image, question, ledger, seed, deadline, progress)
        attempts.append(described)
        if described.error is None:
            scene = f"{described.answer.strip()}\n{scene}".strip()
        else:
            notes.append(f"scene description failed: {described.error}")
    if not scene.strip():
        raise ConfigError("formulation needs a scene description (text or an image)")

    messages = formulation_messages(domain_text, scene, goal, example)
    grammar = None
    if constrain:
        objects = candidate_objects(scene, signature, _example_objects(example))
        grammar = problem_grammar(signature, objects)
    if max_tokens is None:
        base = len(example.problem_pddl) if example is not None else 600
        max_tokens = max(384, 2 * base // 3)

    errors: list[str] = []
    grammar_applied = constrain
    last_problem = ""
    task: Task | None = None
    rounds = 0
    previous: tuple[str, str] | None = None
    timed_out = False
    for rnd in range(1 + repair_rounds):
        if deadline is not None and deadline.passed():
            timed_out = True
            errors.append(_time_limit_error(deadline, attempts))
            break
        request_messages: tuple[ChatMessage, ...] = messages
        if previous is not None:
            request_messages = messages + (
                ChatMessage("assistant", previous[0]),
                ChatMessage("user", prompt.fill("repair", errors=f"- {previous[1]}")),
            )
        request = LLMRequest(
            messages=request_messages,
            temperature=0.0,
            seed=seed,
            max_tokens=max_tokens,
            grammar=grammar,
            deadline=deadline,
            progress=progress,
        )
        key = request_key(model.identity, request)
        rounds = rnd + 1
        try:
            completion = problem_model.complete(request)
        except ContextOverflowError as exc:
            errors.append(f"the prompt does not fit the model's context: {exc}")
            attempts.append(
                FormulationAttempt(
                    rnd + 1, "problem", key, "", "error", grammar is not None, errors[-1]
                )
            )
            break
        sample = completion.samples[0]
        if Fallback.NO_GRAMMAR in sample.fallbacks or Fallback.NO_GRAMMAR in completion.fallbacks:
            grammar_applied = False
        timed_out = sample.timed_out
        text, error = (None, None) if timed_out else extract_problem(sample.text)
        if text is not None:
            last_problem = text
            task, error = check_problem(domain, text)
        attempts.append(
            FormulationAttempt(
                round=rnd + 1,
                kind="problem",
                request_key=key,
                answer=sample.text,
                finish_reason=sample.finish_reason.value,
                grammar=grammar is not None,
                error=error,
                prompt_tokens=completion.usage.prompt_tokens,
                completion_tokens=completion.usage.completion_tokens,
                wall_time_s=completion.usage.wall_time_s,
            )
        )
        if timed_out:  # by our deadline, or by one a wrapper of the model put on the call
            errors.append(_time_limit_error(deadline, attempts))
            attempts[-1] = replace(attempts[-1], error=errors[-1])
            break
        if error is None:
            break
        errors.append(error)
        task = None
        previous = (sample.text.strip() or "(empty answer)", error)

    return FormulationResult(
        ok=task is not None,
        task=task,
        problem_pddl=last_problem,
        rounds=rounds,
        errors=tuple(errors),
        attempts=tuple(attempts),
        grammar_used=grammar is not None and grammar_applied,
        scene=scene,
        example_source=example.source if example is not None else "none",
        prompt_version=prompt.version,
        wall_time_s=time.perf_counter() - start,
        notes=tuple(notes),
        time_limit_reached=timed_out,
    )


def _time_limit_error(deadline: Deadline | None, attempts: list[FormulationAttempt]) -> str:
    """Say that time ran out, and how far the model had got: the stage's one-line reason."""
    tokens = sum(a.completion_tokens for a in attempts)
    rounds = sum(1 for a in attempts if a.kind == "problem")
    limit = "the time limit" if deadline is None else f"time limit of {deadline.limit_s:g} s"
    return (
        f"{limit} reached after {tokens} generated tokens "
        f"in {rounds} model call{'' if rounds == 1 else 's'}"
    )


def _describe(
    model: LanguageModel,
    image: Image,
    question: str,
    ledger: UsageLedger | None,
    seed: int,
    deadline: Deadline | None,
    progress: ProgressCallback | None,
) -> FormulationAttempt:
    """Ask the paper's scene question about ``image``; a model without vision is noted."""
    metered = ledger.meter(model, SCENE_STAGE) if ledger is not None else model
    request = LLMRequest(
        messages=(ChatMessage("user", question, images=(image,)),),
        temperature=0.0,
        seed=seed,
        max_tokens=512,
        deadline=deadline,
        progress=progress,
    )
    key = request_key(model.identity, request)
    try:
        completion = metered.complete(request)
    except (NsplanError, ValueError) as exc:
        # A text-only model refuses images (LLMConfigError): the stage goes on with the text.
        return FormulationAttempt(
            0, "scene", key, "", "error", False, f"{type(exc).__name__}: {exc}"
        )
    sample = completion.samples[0]
    error = None if sample.text.strip() else "the scene description is empty"
    if sample.timed_out:
        error = "the time limit was reached while describing the scene"
    return FormulationAttempt(
        0,
        "scene",
        key,
        sample.text,
        sample.finish_reason.value,
        False,
        error,
        completion.usage.prompt_tokens,
        completion.usage.completion_tokens,
        completion.usage.wall_time_s,
    )
