"""The paper's LLM translation: the answer is checked like any program, fallback only on request."""

from __future__ import annotations

import re

import pytest

from nsplan.errors import RobotProgramError
from nsplan.model import Literal, Plan
from nsplan.robot import build_grammar, translate
from robot.robot_support import ScriptedModel, benchmark

# A two-step problem: the generated 3-block task with the goal "b1 on the table at p1".
TASK = benchmark("blocksworld-new")[0].with_problem(goal=[Literal(("on-table", ("b1", "p1")))])
PLAN = Plan.of(["(unstack b1 b2)", "(put-down b1 p1)"])


def test_a_correct_model_answer_is_accepted_as_the_llms() -> None:
    """A model program that passes the check is returned as translator "llm"."""
    model = ScriptedModel('pick("b1")\nplace("b1", "p1")\n')
    program = translate(TASK, PLAN, translator="llm", model=model)
    assert program.translator == "llm"
    assert program.calls == (("pick", ("b1",)), ("place", ("b1", "p1")))
    request = model.requests[0]
    assert request.grammar is not None and request.temperature == 0.0
    prompt = "\n".join(m.content for m in request.messages)
    assert "place(block, target)" in prompt and "(put-down b1 p1)" in prompt


def test_a_wrong_model_answer_is_an_error_without_fallback() -> None:
    """A program that does not replay the plan is rejected, naming the line."""
    model = ScriptedModel('pick("b1")\nplace("b1", "p2")\n')
    with pytest.raises(RobotProgramError, match="line 2"):
        translate(TASK, PLAN, translator="llm", model=model)


def test_fallback_is_recorded_and_never_passes_for_the_llms_success() -> None:
    """With fallback, the deterministic program is used and the model's failure is recorded."""
    model = ScriptedModel("import os\n")
    program = translate(TASK, PLAN, translator="llm", model=model, fallback=True)
    assert program.translator == "llm+fallback"
    assert program.llm_text == "import os\n"
    assert program.llm_error is not None and "imports are not allowed" in program.llm_error
    record = program.to_record()
    assert record["translator"] == "llm+fallback" and record["llm_error"]


def test_the_grammar_fixes_the_number_of_lines_and_the_objects() -> None:
    """The GBNF grammar asks for exactly one call line per plan step over known objects."""
    grammar = build_grammar(TASK, PLAN, translate(TASK, PLAN).primitives)
    assert re.search(r"^root ::= line line$", grammar, re.M)
    assert '"\\"b1\\""' in grammar and '"\\"p6\\""' in grammar
    assert 'c1 ::= "place(" obj ", " obj ")"' in grammar


@pytest.mark.slow
@pytest.mark.embedded
def test_embedded_model_answers_in_the_grammar_and_is_checked() -> None:
    """The embedded model's program follows the grammar; the check decides, fallback is marked."""
    from nsplan.llm import make_model

    model = make_model("embedded")
    try:
        program = translate(TASK, PLAN, translator="llm", model=model, fallback=True)
    finally:
        model.close()
    assert program.llm_text is not None
    lines = [line for line in program.llm_text.splitlines() if line.strip()]
    assert len(lines) == len(PLAN)
    assert all(re.fullmatch(r'(pick|place)\("[a-z0-9]+"(, "[a-z0-9]+")?\)', x) for x in lines)
    if program.translator == "llm":
        assert program.llm_error is None
    else:
        assert program.translator == "llm+fallback" and program.llm_error
    assert program.calls == (("pick", ("b1",)), ("place", ("b1", "p1")))
