"""Step-wise sampling (``constrain="applicable"``): one call per line, applicable actions only.

The fake model below answers from the alternatives of each request's grammar, so it can only
write what the grammar offers; the tests check that what it is offered is exactly the set of
actions applicable in the state its prefix reached, and that the tree and the search follow.
"""

from __future__ import annotations

import random
import re
import time

import pytest

from mcts.mcts_support import generated, sample, segment
from nsplan.errors import ConfigError
from nsplan.grammars import action_text, step_grammar
from nsplan.llm import ChatMessage, Completion, LLMRequest, ModelIdentity, ModelInfo, Usage
from nsplan.mcts import MCTSPlanner
from nsplan.mcts.stepwise import StepRequest, StepTally, sample_stepwise
from nsplan.model import Task
from nsplan.pipeline.methods import resolve_method
from nsplan.planners import Budget

_PROMPT = (ChatMessage("user", "plan"),)
_ALT = re.compile(r'"([^"\\]*)"')


def _offered(grammar: str) -> list[str]:
    """Return the action texts a step grammar offers (the alternatives inside its group)."""
    group = grammar[grammar.index('"(" (') + 5 : grammar.rindex(') ")"')]
    return [f"({t})" for t in _ALT.findall(group)]


class GrammarModel:
    """A LanguageModel that writes one of the grammar's actions, or ends where it may.

    ``choose(offered, prefix_lines, rng)`` picks the action text, or None to end the turn
    (only honoured where the grammar allows the end). Like llama.cpp it returns the
    assistant prefill followed by the continuation (``echo=False``: the continuation only).
    For testing the stage's logic only, never reported as a model result.
    """

    def __init__(self, choose, *, echo: bool = True) -> None:  # type: ignore[no-untyped-def]
        self.choose = choose
        self.echo = echo
        self.requests: list[LLMRequest] = []

    @property
    def identity(self) -> ModelIdentity:
        return ModelIdentity("grammar-fake", "grammar-fake")

    def complete(self, request: LLMRequest) -> Completion:
        self.requests.append(request)
        assert request.grammar is not None and request.n == 1
        last = request.messages[-1]
        prefix = last.content if last.role == "assistant" else ""
        lines = prefix.split("\n") if prefix else []
        rng = random.Random(f"{request.seed}:{request.first_sample}")
        pick = self.choose(_offered(request.grammar), lines, rng)
        may_end = request.grammar.startswith('root ::= ("\\n"')
        if pick is None and not may_end:
            pick = _offered(request.grammar)[0]
        new = "" if pick is None else ("\n" if lines else "") + pick
        text = (prefix if self.echo else "") + new
        s = sample(request.first_sample, text)
        return Completion((s,), Usage(100 + len(prefix), len(new), 0.001), "grammar-fake")

    def info(self) -> ModelInfo:
        return ModelInfo("grammar-fake", "grammar-fake", 4096, True, True)

    def close(self) -> None:
        pass


def _random_choice(offered: list[str], lines: list[str], rng: random.Random) -> str | None:
    return rng.choice(offered)


def _sub(domain: str = "blocksworld-new", n: int = 3, length: int = 4) -> tuple[Task, list[str]]:
    task, plan = generated(domain, n)
    sub, seg = segment(task, plan, 0, length)
    return sub, [str(s) for s in seg.steps]


def _planner(model: object, **kw: object) -> MCTSPlanner:
    args: dict[str, object] = {"examples": (), "ns": 3, "constrain": "applicable", "seed": 1}
    return MCTSPlanner(model, **(args | kw))  # type: ignore[arg-type]


def _replay(task: Task, lines: list[str]):  # type: ignore[no-untyped-def]
    state = task.init
    for line in lines:
        words = line[1:-1].split()
        state = task.ground(words[0], tuple(words[1:])).apply(state)  # raises if inapplicable
    return state


@pytest.mark.parametrize("domain", ["blocksworld-new", "gripper-new", "barman-new"])
def test_every_step_is_offered_exactly_the_applicable_actions(domain: str) -> None:
    """Each step's grammar offers exactly the actions applicable after its prefix; no drop."""
    sub, _ = _sub(domain, 2, 3)
    model = GrammarModel(_random_choice)
    result = _planner(model, temperature=0.7, max_lines=6).solve(sub, Budget(time_s=60))
    assert model.requests
    for req in model.requests:
        last = req.messages[-1]
        lines = last.content.split("\n") if last.role == "assistant" else []
        state = _replay(sub, lines)
        want = sorted(action_text(a) for a in sub.ground_all() if a.applicable(state))
        assert sorted(_offered(req.grammar or "")) == want
        assert not sub.is_goal(state)  # a sample whose subgoal holds asks no more
    tree = result.details["tree"]
    assert tree["dropped"] == 0 and tree["checked_actions"] > 0
    assert result.stats["applicable_share"] == 1.0
    assert result.stats["step_calls"] == len(model.requests) == result.stats["llm_calls"]
    assert result.stats["step_completion_tokens"] > 0
    assert result.details["constrain"] == "applicable"
    assert sum(result.details["stepwise"]["ends"].values()) == 3


def test_a_model_that_follows_the_witness_reaches_the_subgoal() -> None:
    """Samples that take the witness actions end at the subgoal; MCTS returns that plan."""
    sub, witness = _sub()

    def follow(offered: list[str], lines: list[str], rng: random.Random) -> str | None:
        want = witness[len(lines)]
        assert want in offered  # the witness step is applicable after the witness prefix
        return want

    model = GrammarModel(follow)
    result = _planner(model, temperature=0.7).solve(sub, Budget(time_s=60))
    assert result.solved and result.by_model
    assert [str(s) for s in result.plan.steps] == witness  # type: ignore[union-attr]
    assert result.details["stepwise"]["ends"]["goal"] == 3
    assert result.stats["step_calls"] == 3 * len(witness)
    assert result.details["tree"]["nodes"] == len(witness) + 1  # the three samples coalesce


def test_the_end_marker_ends_a_sample_but_never_the_first_line() -> None:
    """An empty continuation ends the sample after its first line; the first is required."""
    sub, _ = _sub()
    model = GrammarModel(lambda offered, lines, rng: None)
    result = _planner(model, temperature=0.7, ns=2).solve(sub, Budget(time_s=60))
    ends = result.details["stepwise"]["ends"]
    assert ends["end-marker"] == 2
    assert result.stats["step_calls"] == 4  # the forced first line, then the end, twice
    assert result.details["tree"]["accepted_actions"] == 2


def test_the_prefill_echo_and_a_bare_continuation_give_the_same_plans() -> None:
    """llama.cpp echoes the assistant prefill; a server that does not is read the same way."""
    sub, _ = _sub()
    texts = []
    for echo in (True, False):
        model = GrammarModel(_random_choice, echo=echo)
        result = _planner(model, temperature=0.7, max_lines=5).solve(sub, Budget(time_s=60))
        texts.append([r["texts"] for r in result.details["rounds"]])
    assert texts[0] == texts[1] and any(t for t in texts[0][0])


def test_weights_are_the_log_probabilities_of_the_action_text() -> None:
    """A step's weight sums its ``(...)`` tokens only, not the newline or the prefill."""
    sub, _ = _sub()
    spec = StepRequest(_PROMPT, 2, 0.7, 5, 4, 256, None)
    plans = sample_stepwise(GrammarModel(_random_choice), sub, spec, 0, StepTally())
    steps = [s for p in plans for s in p.steps]
    assert len(steps) >= 2
    # The fake's tokens are characters at -0.5 each: the weight is -0.5 per character.
    assert all(s.weight == pytest.approx(-0.5 * len(s.text)) for s in steps)
    assert all(s.text == str(s.step) for s in steps)


def test_greedy_steps_are_asked_once_per_prefix() -> None:
    """At temperature 0 the ns samples are one path: each step is asked once, then reused."""
    sub, _ = _sub()
    model = GrammarModel(_random_choice)
    result = _planner(model, temperature=0.0, ns=4, max_lines=5).solve(sub, Budget(time_s=60))
    record = result.details["stepwise"]
    assert record["memo_hits"] == 3 * record["step_calls"]
    assert result.details["tree"]["edges"] == record["step_calls"] - record["ends"]["end-marker"]


def test_the_token_cap_ends_a_sample() -> None:
    """A sample stops once its completion tokens reach max_tokens."""
    sub, _ = _sub()
    model = GrammarModel(_random_choice)
    result = _planner(model, temperature=0.7, ns=1, max_tokens=10).solve(sub, Budget(time_s=60))
    assert result.details["stepwise"]["ends"]["token-cap"] == 1
    assert result.stats["step_calls"] == 1  # one action line is already more than 10 tokens


def test_bad_constrain_values_are_refused() -> None:
    """An unknown constrain value is a ConfigError naming the allowed ones."""
    with pytest.raises(ConfigError, match="applicable"):
        _planner(GrammarModel(_random_choice), constrain="applicabel")
    with pytest.raises(ConfigError, match="constrain must be one of"):
        resolve_method("mcts:constrain=stepwise")
    with pytest.raises(ConfigError, match="constrain must be one of"):
        resolve_method("mcts-nodecomp:constrain=Applicable")
    assert resolve_method("mcts:constrain=applicable").label == "mcts:constrain=applicable"
    assert resolve_method("mcts").params["constrain"] == "grammar"


def test_the_step_grammar_requires_a_first_line_and_lets_later_ones_end() -> None:
    """The first line is one offered action; a later one is a newline and an action, or none."""
    sub, _ = _sub()
    acts = [a for a in sub.ground_all() if a.applicable(sub.init)]
    first, later = step_grammar(acts, first=True), step_grammar(acts, first=False)
    assert first.startswith('root ::= "(" (') and later.startswith('root ::= ("\\n" "(" (')
    assert later.rstrip().endswith(")?")
    assert sorted(_offered(first)) == sorted(action_text(a) for a in acts)
    with pytest.raises(ConfigError):
        step_grammar([], first=True)


@pytest.mark.slow
def test_the_embedded_model_samples_only_applicable_actions() -> None:
    """The real embedded model (shipped adapter) under step grammars: no sampled line drops."""
    from nsplan.llm import make_model

    sub, _ = _sub("gripper-new", 2, 2)
    model = make_model("embedded?threads=1")
    planner = MCTSPlanner(
        model, examples=(), ns=2, temperature=0.7, constrain="applicable", max_lines=4, seed=0
    )
    start = time.perf_counter()
    result = planner.solve(sub, Budget(time_s=300))
    elapsed = time.perf_counter() - start
    record = result.details["stepwise"]
    tree = result.details["tree"]
    print(f"embedded step-wise: {elapsed:.1f} s, {record}")
    assert tree["dropped"] == 0 and tree["checked_actions"] >= 2
    assert record["step_calls"] >= 2 and result.details["constrain"] == "applicable"
    # The prompt cache: a step that continues a prefix reads only its newest line.
    assert record["later_call_mean_s"] < record["first_call_mean_s"]


@pytest.mark.parametrize("method", ["mcts-nodecomp", "mcts:decomposer=agenda"])
def test_the_methods_pass_constrain_applicable_to_the_planner(method: str) -> None:
    """Through the method registry every model call of the planner is a step call."""
    from nsplan.pipeline.methods import make_method

    task, witness = generated("gripper-new", 2)
    lines = [str(s) for s in witness.steps]

    def follow(offered: list[str], prefix: list[str], rng: random.Random) -> str | None:
        return next((w for w in lines if w in offered), offered[0])

    model = GrammarModel(follow)
    sep = "," if ":" in method else ":"
    planner = make_method(f"{method}{sep}constrain=applicable,ns=2", model=model)
    planner.solve(task, Budget(time_s=120))
    plans = [r for r in model.requests if r.grammar and r.grammar.startswith("root ::= ")]
    assert plans and all(
        r.grammar.startswith(('root ::= "(" (', 'root ::= ("\\n" "(" ('))  # type: ignore[union-attr]
        for r in plans
    )


def _one_line_then_end(offered: list[str], lines: list[str], rng: random.Random) -> str | None:
    return None if lines else offered[0]


def test_applicable_to_goal_offers_no_end_before_the_subgoal_holds() -> None:
    """`applicable` lets a model stop after one line; `applicable-to-goal` makes it go on."""
    sub, _ = _sub("gripper-new", 2, 3)
    stops = GrammarModel(_one_line_then_end)
    result = _planner(stops, max_lines=5).solve(sub, Budget(time_s=60))
    assert result.details["stepwise"]["ends"]["end-marker"] == 3
    goes_on = GrammarModel(_one_line_then_end)
    result = _planner(goes_on, constrain="applicable-to-goal", max_lines=5).solve(
        sub, Budget(time_s=60)
    )
    ends = result.details["stepwise"]["ends"]
    assert ends["end-marker"] == 0 and sum(ends.values()) == 3
    later = [r for r in goes_on.requests if r.messages[-1].role == "assistant"]
    assert later and all(r.grammar and r.grammar.startswith('root ::= "\\n"') for r in later)
    assert result.details["constrain"] == "applicable-to-goal"
    actions = sub.ground_all()
    assert step_grammar(actions, first=False).startswith('root ::= ("\\n"')
    assert step_grammar(actions, first=False, may_end=False).endswith(') ")"\n')


def test_applicable_to_goal_caps_later_samples_at_twice_the_first_goal() -> None:
    """After a sample reaches the subgoal in k lines, the round's later ones stop at 2k + 2."""
    sub, witness = _sub("blocksworld-new", 3, 2)
    started = [0]

    def first_follows(offered: list[str], lines: list[str], rng: random.Random) -> str | None:
        if not lines:
            started[0] += 1
        return witness[len(lines)] if started[0] == 1 else rng.choice(offered)  # then wander

    model = GrammarModel(first_follows)
    planner = _planner(model, constrain="applicable-to-goal", max_lines=40, temperature=0.7)
    result = planner.solve(sub, Budget(time_s=60))
    cap = 2 * len(witness) + 2
    per_sample: dict[int, int] = {}
    for req in model.requests:
        per_sample[req.first_sample] = per_sample.get(req.first_sample, 0) + 1
    assert per_sample[0] == len(witness)
    assert all(calls <= cap for calls in per_sample.values())
    assert result.details["stepwise"]["ends"]["step-cap"] >= 1
    assert result.solved and [str(s) for s in result.plan.steps] == witness  # type: ignore[union-attr]
