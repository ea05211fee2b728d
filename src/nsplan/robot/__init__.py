"""Robot programs: a validated plan as a checked, straight-line program of robot primitives.

::

    from nsplan.robot import translate, check_program

    program = translate(task, plan)                     # the domain's deterministic translator
    program.source                                      # Python text: pick("b3") ...
    program.calls                                       # (("pick", ("b3",)), ...)
    check_program(text, task, plan, primitives=program.primitives)  # any text, e.g. an LLM's

Programs are never executed: ``nsplan.sim`` interprets ``calls`` with its own primitives.
"""

from nsplan.robot.checker import check_program
from nsplan.robot.domains import DOMAIN_PRIMITIVES
from nsplan.robot.llm_translate import build_grammar, build_prompt
from nsplan.robot.primitives import ActionRule, Call, Primitive, PrimitiveSet, generic_primitives
from nsplan.robot.program import RobotProgram, render_source
from nsplan.robot.translate import TRANSLATORS, primitives_for, translate

__all__ = [
    "DOMAIN_PRIMITIVES",
    "TRANSLATORS",
    "ActionRule",
    "Call",
    "Primitive",
    "PrimitiveSet",
    "RobotProgram",
    "build_grammar",
    "build_prompt",
    "check_program",
    "generic_primitives",
    "primitives_for",
    "render_source",
    "translate",
]
