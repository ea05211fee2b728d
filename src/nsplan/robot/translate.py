"""Translate a validated plan into a checked robot program: by domain rules, generically, or by LLM.

The paper has the language model translate the plan PDDL into code over predefined
primitives (III-C, V-C). Here that is one option (``translator="llm"``); the default is a
deterministic translator, because the translation of a plan is fully determined by the
primitive rules and needs no model. Whatever made the program, it goes through the same
``check_program``, so an accepted program is always a safe, exact replay of the plan.
"""

from __future__ import annotations

from nsplan.domains import identify
from nsplan.errors import ConfigError, InvalidPlanError, RobotProgramError
from nsplan.llm import LanguageModel
from nsplan.model import Plan, Task, validate
from nsplan.robot.checker import check_program
from nsplan.robot.domains import DOMAIN_PRIMITIVES
from nsplan.robot.llm_translate import ask_model
from nsplan.robot.primitives import PrimitiveSet, generic_primitives
from nsplan.robot.program import RobotProgram, render_source

TRANSLATORS = ("auto", "domain", "generic", "llm")


def primitives_for(task: Task, translator: str = "auto") -> PrimitiveSet:
    """Choose the primitive set: the recognised domain's, or one per action schema.

    ``"auto"`` and ``"llm"`` use the domain's set when the domain is recognised, else the
    generic one; ``"domain"`` insists on a recognised domain; ``"generic"`` never uses one.
    """
    if translator not in TRANSLATORS:
        raise ConfigError(f"unknown translator {translator!r}; known: {', '.join(TRANSLATORS)}")
    if translator == "generic":
        return generic_primitives(task)
    name = identify(task.domain)
    if name is None:
        if translator == "domain":
            raise ConfigError(
                f"no domain translator for domain {task.domain_name!r}: it is none of the "
                f"benchmark domains {', '.join(DOMAIN_PRIMITIVES)}; use --translator generic"
            )
        return generic_primitives(task)
    return DOMAIN_PRIMITIVES[name]


def translate(
    task: Task,
    plan: Plan,
    *,
    translator: str = "auto",
    model: LanguageModel | None = None,
    fallback: bool = False,
    max_tokens_per_step: int = 24,
) -> RobotProgram:
    """Turn a valid ``plan`` into a checked ``RobotProgram``.

    A plan that does not validate is refused with ``InvalidPlanError`` (the validator's
    message). With ``translator="llm"`` the model writes the program; if its answer fails
    the check, ``RobotProgramError`` is raised unless ``fallback`` is set, in which case the
    deterministic program is returned with ``translator="llm+fallback"`` and the model's
    answer and error recorded, so a fallback is never mistaken for the model's success.
    """
    report = validate(task, plan)
    if not report.valid:
        raise InvalidPlanError(f"refusing to translate: {report.describe()}")
    prims = primitives_for(task, translator)
    title = f"{task.domain_name} problem {task.name}"
    made_by = "generic" if prims.name == "generic" else "domain"
    deterministic = render_source(prims.expected_calls(plan), plan, prims, title)
    if translator != "llm":
        return check_program(deterministic, task, plan, primitives=prims, translator=made_by)
    if model is None:
        raise ConfigError("translator 'llm' needs a language model")
    answer = ask_model(model, task, plan, prims, max_tokens_per_step=max_tokens_per_step)
    try:
        checked = check_program(answer, task, plan, primitives=prims, translator="llm")
    except RobotProgramError as exc:
        if not fallback:
            raise
        program = check_program(deterministic, task, plan, primitives=prims, translator=made_by)
        return RobotProgram(
            program.source,
            program.calls,
            "llm+fallback",
            prims,
            program.lines,
            llm_text=answer,
            llm_error=str(exc),
        )
    return RobotProgram(checked.source, checked.calls, "llm", prims, checked.lines, llm_text=answer)
