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
)
from nsplan.formulation.result import FormulationAttempt, FormulationResult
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
from nsplan.prompts import PromptTemplate, load_prompt, without_comments

__all__ = [
    "FormulationAttempt",
    "FormulationResult",
    "check_problem",
    "extract_problem",
    "formulate",
    "formulation_messages",
]

#: The ledger stage names this module books model calls to.
STAGE = "formulation"
SCENE_STAGE = "formulation-scene"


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
    (``use_example=False``: none). Raises only on bad input (a domain that does not parse, no
    scene) and on model failures that are not the answer's fault (unreachable server); a
    context overflow and the ``deadline`` (``Deadline.after(30)``) end the stage cleanly.
    """
    if repair_rounds < 0:
        raise ConfigError(f"repair_rounds must be >= 0, not {repair_rounds}")
    start = time.perf_counter()
    from nsplan.pddl import parse_domain

    domain = parse_domain(domain_text)  # once: every candidate problem is checked against it
    signature, prompt = domain_signature(domain), load_prompt("formulation")
    example = (example or formulation_example(domain)) if use_example else None
    notes: tuple[str, ...] = ()
    attempts: list[FormulationAttempt] = []
    problem_model = ledger.meter(model, STAGE) if ledger is not None else model

    if image is not None:
        question = prompt.section("scene-question").strip()
        described = _describe(model, image, question, ledger, seed, deadline, progress)
        attempts.append(described)
        scene, notes = _described_scene(scene, described)
    if not scene.strip():
        raise ConfigError("formulation needs a scene description (text or an image)")

    messages = formulation_messages(domain_text, scene, goal, example)
    objects = candidate_objects(scene, signature, _example_objects(example)) if constrain else None
    grammar = problem_grammar(signature, objects) if objects is not None else None
    if max_tokens is None:  # room for a problem twice the example's size (in tokens)
        max_tokens = max(384, 2 * (len(example.problem_pddl) if example else 600) // 3)

    base = LLMRequest(
        messages=messages,
        temperature=0.0,
        seed=seed,
        max_tokens=max_tokens,
        grammar=grammar,
        deadline=deadline,
        progress=progress,
    )
    loop = _Loop(grammar_applied=constrain)
    for rnd in range(1 + repair_rounds):
        if deadline is not None and deadline.passed():
            loop.timed_out = True
            loop.errors.append(_time_limit_error(deadline, attempts))
            break
        request = replace(base, messages=messages + _repair_turn(loop.previous, prompt))
        loop.rounds = rnd + 1
        if not _round(loop, rnd + 1, request, model, problem_model, domain, attempts, deadline):
            break

    return loop.result(
        attempts,
        grammar=grammar is not None,
        scene=scene,
        example_source=example.source if example is not None else "none",
        prompt_version=prompt.version,
        wall_time_s=time.perf_counter() - start,
        notes=notes,
    )


def _described_scene(scene: str, described: FormulationAttempt) -> tuple[str, tuple[str, ...]]:
    """Put the model's description of the image before the scene text; note a failure."""
    if described.error is not None:
        return scene, (f"scene description failed: {described.error}",)
    return f"{described.answer.strip()}\n{scene}".strip(), ()


def _repair_turn(
    previous: tuple[str, str] | None, prompt: PromptTemplate
) -> tuple[ChatMessage, ...]:
    """Return the turns that show the model its last wrong answer and what was wrong."""
    if previous is None:
        return ()
    answer, error = previous
    return (
        ChatMessage("assistant", answer),
        ChatMessage("user", prompt.fill("repair", errors=f"- {error}")),
    )


@dataclass
class _Loop:
    """What the write-check-repair rounds have found so far."""

    grammar_applied: bool
    errors: list[str] = field(default_factory=list)
    last_problem: str = ""
    task: Task | None = None
    rounds: int = 0
    #: The last wrong answer and what was wrong with it, shown to the model next round.
    previous: tuple[str, str] | None = None
    timed_out: bool = False

    def result(
        self, attempts: list[FormulationAttempt], *, grammar: bool, **about: Any
    ) -> FormulationResult:
        """Return the stage's outcome; ``about`` are the result's descriptive fields."""
        return FormulationResult(
            ok=self.task is not None,
            task=self.task,
            problem_pddl=self.last_problem,
            rounds=self.rounds,
            errors=tuple(self.errors),
            attempts=tuple(attempts),
            grammar_used=grammar and self.grammar_applied,
            time_limit_reached=self.timed_out,
            **about,
        )


def _round(
    loop: _Loop,
    number: int,
    request: LLMRequest,
    model: LanguageModel,
    problem_model: LanguageModel,
    domain: Domain,
    attempts: list[FormulationAttempt],
    deadline: Deadline | None,
) -> bool:
    """Ask for a problem once and check it; return whether another round should follow."""
    key = request_key(model.identity, request)
    grammar = request.grammar is not None
    try:
        completion = problem_model.complete(request)
    except ContextOverflowError as exc:
        loop.errors.append(f"the prompt does not fit the model's context: {exc}")
        attempts.append(
            FormulationAttempt(number, "problem", key, "", "error", grammar, loop.errors[-1])
        )
        return False
    sample = completion.samples[0]
    if Fallback.NO_GRAMMAR in sample.fallbacks or Fallback.NO_GRAMMAR in completion.fallbacks:
        loop.grammar_applied = False
    loop.timed_out = sample.timed_out
    text, error = (None, None) if loop.timed_out else extract_problem(sample.text)
    if text is not None:
        loop.last_problem = text
        loop.task, error = check_problem(domain, text)
    attempts.append(
        FormulationAttempt(
            round=number,
            kind="problem",
            request_key=key,
            answer=sample.text,
            finish_reason=sample.finish_reason.value,
            grammar=grammar,
            error=error,
            prompt_tokens=completion.usage.prompt_tokens,
            completion_tokens=completion.usage.completion_tokens,
            wall_time_s=completion.usage.wall_time_s,
        )
    )
    if loop.timed_out:  # by our deadline, or by one a wrapper of the model put on the call
        loop.errors.append(_time_limit_error(deadline, attempts))
        attempts[-1] = replace(attempts[-1], error=loop.errors[-1])
        return False
    if error is None:
        return False
    loop.errors.append(error)
    loop.task = None
    loop.previous = (sample.text.strip() or "(empty answer)", error)
    return True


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
