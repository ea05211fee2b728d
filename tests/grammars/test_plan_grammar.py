"""The plan grammar: deterministic GBNF over the task's actions, accepted by llama.cpp."""

from __future__ import annotations

import re
from collections.abc import Iterator

import pytest

from mcts.mcts_support import generated
from nsplan.errors import ConfigError
from nsplan.grammars import gbnf_literal, plan_grammar
from nsplan.llm import ChatMessage, LLMRequest
from nsplan.llm.embedded import EmbeddedConfig, EmbeddedModel, find_embedded_model
from nsplan.model import Task


@pytest.fixture(scope="module")
def task() -> Task:
    """Blocksworld-new with two blocks."""
    return generated("blocksworld-new", 2)[0]


def test_ground_grammar_lists_every_ground_action_once_sorted(task: Task) -> None:
    """ground=True offers exactly task.ground_all(), grouped per schema, sorted."""
    text = plan_grammar(task)
    quoted = re.findall(r'"([a-z][^"]*)"', text)
    offered = sorted(q for q in quoted if " " in q)
    assert offered == sorted(" ".join((a.name, *a.args)) for a in task.ground_all())
    assert text == plan_grammar(task)  # deterministic
    assert text.startswith('root ::= step ("\\n" step){0,39} "\\n"?\nstep ::= "(" action ")"\n')


def test_lifted_grammar_uses_typed_objects(task: Task) -> None:
    """ground=False writes schema names followed by objects of the parameter types."""
    text = plan_grammar(task, ground=False, max_lines=5)
    assert 'root ::= step ("\\n" step){0,4} "\\n"?' in text
    assert '"stack" " " obj0 " " obj0' in text.replace("\n", " ")
    assert 'obj0 ::= "b1" | "b2"' in text


def test_bad_max_lines_is_a_config_error(task: Task) -> None:
    """max_lines below 1 cannot make a plan grammar."""
    with pytest.raises(ConfigError):
        plan_grammar(task, max_lines=0)


def test_first_applicable_restricts_the_first_line_to_applicable_actions(task: Task) -> None:
    """With first_applicable the first line offers exactly the actions applicable in init."""
    text = plan_grammar(task, first_applicable=True, max_lines=4)
    assert text.startswith(
        'root ::= first ("\\n" step){0,3} "\\n"?\nfirst ::= "(" ("unstack b2 b1") ")"'
    )
    with pytest.raises(ConfigError):
        plan_grammar(task, ground=False, first_applicable=True)


def test_a_plan_may_end_right_after_its_last_action(task: Task) -> None:
    """The end of turn is allowed after ``)`` without a newline (a bug fixed: the tuned policy,
    trained on plans that end with ``)<|im_end|>``, was forced to write a newline and then
    ran on to max_lines in every sample)."""
    text = plan_grammar(task, max_lines=3)
    assert 'step ::= "(" action ")"\n' in text and '"\\n"?' in text.splitlines()[0]
    assert plan_grammar(task, max_lines=1).splitlines()[0] == 'root ::= step "\\n"?'


def test_gbnf_literal_escapes() -> None:
    """Quotes, backslashes and newlines are escaped."""
    assert gbnf_literal('a"b\\c\n') == '"a\\"b\\\\c\\n"'


@pytest.fixture(scope="module")
def model() -> Iterator[EmbeddedModel]:
    """The embedded model on one thread (the test machine is shared)."""
    m = EmbeddedModel(EmbeddedConfig(find_embedded_model(), n_ctx=1024, n_threads=1))
    yield m
    m.close()


@pytest.mark.embedded
@pytest.mark.slow
@pytest.mark.parametrize(("ground", "first"), [(True, False), (False, False), (True, True)])
def test_llama_cpp_accepts_the_grammar_and_follows_it(
    task: Task, model: EmbeddedModel, ground: bool, first: bool
) -> None:
    """The embedded model under the grammar writes only action lines of the task.

    Also pins down what llama.cpp reports: log-probabilities from before the grammar mask
    (a token the grammar forces is not reported at log-probability 0).
    """
    request = LLMRequest(
        messages=(ChatMessage("user", "Write a blocksworld plan, one action per line."),),
        n=1,
        temperature=0.7,
        max_tokens=24,
        grammar=plan_grammar(task, ground=ground, first_applicable=first),
    )
    (sample,) = model.complete(request).samples
    lines = sample.text.split("\n")
    complete = lines if sample.text.endswith("\n") else lines[:-1]
    names = {" ".join((a.name, *a.args)) for a in task.ground_all()}
    assert complete and complete[0].startswith("(")
    for line in filter(None, complete):
        assert line.startswith("(") and line.endswith(")")
        if ground:
            assert line[1:-1] in names
        else:
            assert line[1:].split()[0] in task.schemas
    assert min(t.logprob for t in sample.tokens) < -1.0
    if first:
        assert complete[0] == "(unstack b2 b1)"
