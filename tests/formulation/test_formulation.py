"""Stage 1, planning formulation, with a scripted model: success, repair, clean failure."""

from __future__ import annotations

import random
import re

import pytest

from nsplan.domains import get_domain
from nsplan.errors import ConfigError, PDDLError
from nsplan.formulation import formulate, formulation_accuracy
from nsplan.formulation.formulate import extract_problem
from nsplan.grammars import candidate_objects, domain_signature, problem_grammar
from nsplan.llm import Image, UsageLedger
from nsplan.pddl import parse_task
from pipeline.formul_fake import ScriptedModel
from support import DATA

PAPER = ("blocksworld-new", "gripper-new", "barman-new")


def _problem(domain: str, n: int = 3, index: int = 0):  # type: ignore[no-untyped-def]
    d = get_domain(domain)
    return d, d.generate(n=n, seed=0, index=index)


@pytest.mark.parametrize("domain", PAPER)
def test_true_answer_formulates_exactly(domain: str) -> None:
    """A model that answers the generator's own problem PDDL (a stand-in that can do the job,
    used to test the stage's logic) passes in one round, and scores an exact match."""
    d, p = _problem(domain)
    model = ScriptedModel([f"Here it is:\n```pddl\n{p.problem_pddl}```\n"])
    ledger = UsageLedger()
    result = formulate(d.domain_pddl, p.scene_text, p.goal_text, model, ledger=ledger)
    assert result.ok and result.rounds == 1 and result.errors == ()
    assert result.task is not None
    truth = parse_task(d.domain_pddl, p.problem_pddl)
    score = formulation_accuracy(result.task, truth)
    assert score.exact and score.init_recall == 1.0 and score.goal_precision == 1.0
    assert ledger.stage("formulation").calls == 1
    prompt = model.requests[0].messages[-1].content
    assert p.scene_text in prompt and p.goal_text in prompt
    assert "examples/" in result.example_source  # the shipped one-shot example was used
    assert model.requests[0].grammar is not None and result.grammar_used
    rec = result.to_record()
    assert rec["ok"] and rec["attempts"][0]["request_key"]


def test_undeclared_predicate_is_repaired() -> None:
    """A first answer with an undeclared predicate is sent back with the error; the
    corrected second answer passes, and two rounds are recorded."""
    d, p = _problem("blocksworld-new", n=2)
    bad = p.problem_pddl.replace("(hand-empty)", "(handempty)")
    model = ScriptedModel([bad, p.problem_pddl])
    result = formulate(d.domain_pddl, p.scene_text, p.goal_text, model, repair_rounds=2)
    assert result.ok and result.rounds == 2
    assert len(result.errors) == 1 and "handempty" in result.errors[0]
    repair = model.requests[1].messages
    assert repair[-2].role == "assistant" and "(handempty)" in repair[-2].content
    assert "handempty" in repair[-1].content


@pytest.mark.parametrize(
    ("answer", "fragment"),
    [
        ("", "empty"),
        ("I cannot do that.", "no problem"),
        (
            "(define (problem x) (:domain blocksworld-new) (:objects b1 - block) (:init (clear b1)",
            "truncated",
        ),
        (
            "(define (problem x) (:domain blocksworld-new) (:objects b1 - block)"
            " (:init (clear b9)) (:goal (and (clear b1))))",
            "b9",
        ),
        (
            "(define (problem x) (:domain blocksworld-new) (:objects b1 - block)"
            " (:init (clear b1)) (:goal (and (clear b1))))",
            "already holds",
        ),
        (
            "(define (problem x) (:domain blocksworld-new) (:objects b1 - brick)"
            " (:init) (:goal (and (clear b1))))",
            "brick",
        ),
        (
            "(define (problem x) (:domain blocksworld-new) (:objects b1 - block)"
            " (:init (on b1)) (:goal (and (clear b1))))",
            "on",
        ),
    ],
    ids=["empty", "prose", "truncated", "invented-object", "goal-holds", "bad-type", "arity"],
)
def test_garbage_fails_cleanly(answer: str, fragment: str) -> None:
    """Empty, prose, truncated answers and ones with invented objects, unknown types, wrong
    arity or a goal that already holds end the stage with ok=False and the error named,
    never an exception."""
    d, p = _problem("blocksworld-new", n=2)
    model = ScriptedModel([answer])
    result = formulate(d.domain_pddl, p.scene_text, p.goal_text, model, repair_rounds=0)
    assert not result.ok and result.task is None and result.rounds == 1
    assert fragment in result.errors[0], result.errors[0]
    assert result.failure_reason == result.errors[-1]


def test_every_round_fails_then_the_stage_fails() -> None:
    """A model that never gets it right uses 1 + repair_rounds calls, one error each."""
    d, p = _problem("blocksworld-new", n=2)
    model = ScriptedModel(["", "no", "(define (problem x"])
    result = formulate(d.domain_pddl, p.scene_text, p.goal_text, model, repair_rounds=2)
    assert not result.ok and result.rounds == 3 and len(model.requests) == 3
    assert [e.split(":")[0] for e in result.errors] == [
        "the answer is empty",
        "the answer contains no problem",
        "the answer is truncated",
    ]


def test_context_overflow_is_a_clean_failure() -> None:
    """A prompt that does not fit the model ends the stage with a named error."""
    d, p = _problem("barman-new", n=2)
    result = formulate(
        d.domain_pddl, p.scene_text, p.goal_text, ScriptedModel([""], overflow_calls=[0])
    )
    assert not result.ok and result.rounds == 1 and "context" in result.errors[0]


def test_bad_domain_and_options_are_input_errors() -> None:
    """A domain that does not parse, a negative repair count or no scene raise typed errors."""
    model = ScriptedModel([""])
    with pytest.raises(PDDLError):
        formulate("(define (domain x) (:predicates (p ?x)", "s", "g", model)
    d, p = _problem("blocksworld-new", n=2)
    with pytest.raises(ConfigError):
        formulate(d.domain_pddl, p.scene_text, p.goal_text, model, repair_rounds=-1)
    with pytest.raises(ConfigError):
        formulate(d.domain_pddl, "  ", p.goal_text, model)


def test_image_is_described_first() -> None:
    """With an image, the paper's question goes first with the image attached; its answer
    becomes the scene of the formulation prompt, and both calls are recorded."""
    d, p = _problem("gripper-new", n=2)
    model = ScriptedModel([p.scene_text, p.problem_pddl])
    ledger = UsageLedger()
    image = Image(b"\x89PNG fake bytes", "image/png")
    result = formulate(d.domain_pddl, "", p.goal_text, model, image=image, ledger=ledger)
    assert result.ok
    first = model.requests[0].messages[0]
    assert first.images == (image,) and "What objects are on the table?" in first.content
    assert p.scene_text in model.requests[1].messages[-1].content
    assert [a.kind for a in result.attempts] == ["scene", "problem"]
    assert ledger.stage("formulation-scene").calls == 1


def test_no_grammar_backend_is_recorded() -> None:
    """A backend that drops the grammar makes grammar_used False; constrain=False sends none."""
    d, p = _problem("gripper-new", n=2)
    dropped = formulate(
        d.domain_pddl, p.scene_text, p.goal_text, ScriptedModel([p.problem_pddl], grammar=False)
    )
    assert dropped.ok and not dropped.grammar_used
    model = ScriptedModel([p.problem_pddl])
    plain = formulate(d.domain_pddl, p.scene_text, p.goal_text, model, constrain=False)
    assert plain.ok and not plain.grammar_used and model.requests[0].grammar is None


def test_user_domain_gets_a_synthetic_example() -> None:
    """A domain without a shipped example gets a synthetic one that parses against it."""
    domain = (DATA / "logistics" / "domain.pddl").read_text()
    truth = (DATA / "logistics" / "p01.pddl").read_text()
    model = ScriptedModel([truth])
    result = formulate(domain, "trucks and packages: " + truth, "deliver", model)
    assert result.ok and result.example_source == "synthetic"
    assert "Here is an example" in model.requests[0].messages[-1].content


def test_extract_problem_ignores_parentheses_in_comments() -> None:
    """A ';' comment holding a parenthesis does not confuse the cut."""
    text, err = extract_problem("x (define (problem p) ; a ) here\n (:domain d))\ntrailing")
    assert err is None and text is not None and text.endswith("(:domain d))")


@pytest.mark.parametrize(
    "domain", ("blocksworld-new", "gripper-new", "barman-new", "blocksworld", "barman")
)
def test_scene_objects_and_types_are_found(domain: str) -> None:
    """Every object of a generated n=4 problem is a grammar candidate, with its true type
    guessed from the shipped example, so the typed grammar allows the true problem."""
    d, p = _problem(domain, n=4, index=2)
    sig = domain_signature(d.domain_pddl)
    from nsplan.formulation.examples import formulation_example

    objs = candidate_objects(p.scene_text, sig, dict(formulation_example(d.domain_pddl).objects))
    for name, typ in p.objects:
        assert name in objs, name
        assert objs[name] in (typ, None) if not sig.typed else objs[name] == typ, (name, objs[name])
    grammar = problem_grammar(sig, objs)
    for pred, _ in sig.predicates:
        assert f'"({pred}"' in grammar


def test_grammar_without_candidates_allows_any_name() -> None:
    """A scene with no recognisable names gives a grammar over any name token."""
    sig = domain_signature(get_domain("gripper").domain_pddl)
    grammar = problem_grammar(sig, {})
    assert "anyname" in grammar.split("atom-at ::=")[1].splitlines()[0]


def test_accuracy_up_to_renaming_and_partial() -> None:
    """A consistently renamed problem is an exact match; dropping one init fact and changing
    one goal fact lowers exactly init recall and goal precision/recall."""
    d, p = _problem("blocksworld-new", n=6, index=1)
    truth = parse_task(d.domain_pddl, p.problem_pddl)
    rng = random.Random(3)
    blocks = [o for o, t in p.objects if t == "block"]
    shuffled = blocks[:]
    rng.shuffle(shuffled)
    ren = dict(zip(blocks, shuffled, strict=True))
    renamed = re.sub(r"\bb\d+\b", lambda m: ren[m.group(0)], p.problem_pddl)
    score = formulation_accuracy(parse_task(d.domain_pddl, renamed), truth)
    assert score.exact
    m = dict(score.mapping)
    assert sorted(m.values()) == sorted(o for o, _ in p.objects)  # a bijection
    formulated = parse_task(d.domain_pddl, renamed)
    assert {(q, tuple(m[x] for x in args)) for q, args in formulated.init} == set(truth.init)
    head, goal = p.problem_pddl.split("(:goal")
    first_clear = re.search(r"\(clear-table p\d+\)", head)
    assert first_clear is not None
    head = head.replace(first_clear.group(0), "", 1)
    broken = head + "(:goal" + re.sub(r"\(on b\d+ b\d+\)", "(holding b1)", goal, count=1)
    part = formulation_accuracy(parse_task(d.domain_pddl, broken), truth)
    n_init, n_goal = len(truth.init), len(truth.goal)
    assert not part.exact and part.init_precision == 1.0
    assert part.init_recall == pytest.approx((n_init - 1) / n_init)
    assert part.goal_recall == pytest.approx((n_goal - 1) / n_goal)
    assert part.goal_precision == pytest.approx((n_goal - 1) / n_goal)
    assert formulation_accuracy(None, truth).to_record()["formulated"] is False


def test_accuracy_matching_scales() -> None:
    """Renaming 12 blocks of a large problem is recognised without trying 12! bijections."""
    d, p = _problem("blocksworld-new", n=12, index=0)
    truth = parse_task(d.domain_pddl, p.problem_pddl)
    names = [o for o, t in p.objects if t == "block"]
    ren = dict(zip(names, reversed(names), strict=True))
    renamed = re.sub(r"\bb\d+\b", lambda m: ren[m.group(0)], p.problem_pddl)
    assert formulation_accuracy(parse_task(d.domain_pddl, renamed), truth).exact


@pytest.mark.parametrize("folder", ("lights", "briefcase", "gripper"))
def test_synthetic_examples_check(folder: str) -> None:
    """The synthetic example of any test domain is a problem that checks against it, with a
    goal that does not already hold, and it is the same for the same seed."""
    from nsplan.formulation import synthetic_example
    from nsplan.formulation.formulate import check_problem
    from nsplan.pddl import parse_domain

    domain = (DATA / folder / "domain.pddl").read_text()
    ex = synthetic_example(domain, random.Random(1))
    task, error = check_problem(parse_domain(domain), ex.problem_pddl)
    assert error is None and task is not None
    assert synthetic_example(domain, random.Random(1)) == ex
