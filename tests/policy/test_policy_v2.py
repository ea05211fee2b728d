"""The second policy's data: the open-goal prompt, short sub-problems, every suffix, held out."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

from nsplan.errors import ConfigError
from nsplan.mcts.sampling import PlanExample, canonical_key, open_goal, plan_prompt
from nsplan.model import Literal, Plan, PlanStep, atom_str, content_hash, validate
from nsplan.planners import Budget
from nsplan.policy.data import (
    TRAIN_SEED_BASE,
    Skipped,
    generate_problem_examples,
    load_generated,
    problem_examples,
    subproblems,
    training_items,
)
from nsplan.policy.heldout import HeldOut, evaluation_heldout
from nsplan.policy.plan_data import PlanData, prompt_matches, suffixes, unique_plans

V2 = "plan_policy_v2"
V2_DATA = PlanData(V2, "landmarks", suffixes=True)
DOMAINS = [("blocksworld-new", 4), ("gripper-new", 4), ("barman-new", 3)]
_FIXTURE = Path(__file__).parent / "data" / "plan_prompts_v1.json"


def _line(text: str, head: str) -> str:
    (line,) = [row for row in text.splitlines() if row.startswith(head)]
    return line.removeprefix(head)


def _render_before_v2() -> dict[str, str]:
    """Render what tests/policy/data/plan_prompts_v1.json holds, captured before v2 existed."""
    out = {}
    for domain, n in [("blocksworld-new", 3), ("gripper-new", 3), ("barman-new", 2)]:
        task = load_generated(domain, n, 1000, 0)
        out[f"{domain}-v1"] = plan_prompt(task, (), version="plan_policy_v1")[0].content
        out[f"{domain}-v1-fb"] = plan_prompt(
            task, (), feedback=("(x a)",), version="plan_policy_v1"
        )[0].content
        shot = PlanExample(task.init, tuple(task.goal), Plan((PlanStep("foo", ("a",)),)))
        out[f"{domain}-base"] = plan_prompt(task, (shot,))[0].content
    return out


def test_v1_and_the_base_prompt_render_as_before_v2() -> None:
    """The shipped adapter keeps being served the exact text it was trained on."""
    assert _render_before_v2() == json.loads(_FIXTURE.read_text())


def _partly_reached(domain: str, n: int) -> tuple[object, tuple[Literal, ...], tuple[Literal, ...]]:
    """Return a sub-problem where some goal literals hold and some do not, with both lists."""
    task = load_generated(domain, n, TRAIN_SEED_BASE, 0)
    for sub, plan in subproblems(task, Budget(time_s=30)):
        for _, tail, _ in suffixes(sub, plan):
            false = tuple(lit for lit in tail.goal if not lit.holds(tail.init))
            true = tuple(lit for lit in tail.goal if lit.holds(tail.init))
            if false and true:
                return tail, false, true
    raise AssertionError(f"{domain} n={n}: no sub-problem with literals both reached and open")


@pytest.mark.parametrize(("domain", "n"), DOMAINS)
def test_the_open_goal_lists_exactly_the_false_subgoal_literals(domain: str, n: int) -> None:
    """Reach: the false literals; Keep: the true ones; both and the state in canonical order."""
    tail, false, true = _partly_reached(domain, n)
    text = plan_prompt(tail, (), version=V2)[0].content  # type: ignore[arg-type]
    ordered = sorted(tail.goal, key=lambda lit: canonical_key(lit.atom))  # type: ignore[attr-defined]
    reach, keep = _line(text, "Reach: "), _line(text, "Keep: ")
    assert reach == " ".join(str(lit) for lit in ordered if lit in false)
    assert keep == " ".join(str(lit) for lit in ordered if lit in true)
    assert set(reach.split(") (")) and "Goal:" not in text
    state = tail.init  # type: ignore[attr-defined]
    assert _line(text, "State: ") == " ".join(atom_str(a) for a in sorted(state, key=canonical_key))
    # The order is the atoms', not the goal's or the set's: a shuffled goal renders the same.
    shuffled = tail.with_problem(goal=tuple(reversed(tail.goal)))  # type: ignore[attr-defined]
    assert plan_prompt(shuffled, (), version=V2)[0].content == text
    assert prompt_matches(V2, text) and not prompt_matches("plan_policy_v1", text)


def test_canonical_order_counts_numbers_as_numbers() -> None:
    atoms = [("on", ("b10", "b2")), ("on", ("b2", "b10")), ("clear", ("b9",)), ("on", ("b2", "b9"))]
    ordered = sorted(atoms, key=canonical_key)
    assert ordered == [
        ("clear", ("b9",)),
        ("on", ("b2", "b9")),
        ("on", ("b2", "b10")),
        ("on", ("b10", "b2")),
    ]
    goal = (Literal(("on", ("b2", "b9"))), Literal(("clear", ("b9",))))
    assert open_goal(frozenset({("clear", ("b9",))}), goal) == (goal[:1], goal[1:])


@pytest.mark.parametrize(("domain", "n"), DOMAINS)
def test_every_suffix_target_is_valid_from_its_state_and_reaches_the_subgoal(
    domain: str, n: int
) -> None:
    task = load_generated(domain, n, TRAIN_SEED_BASE, 1)
    subs = subproblems(task, Budget(time_s=30), "landmarks")
    assert subs
    for sub, plan in subs:
        tails = suffixes(sub, plan)
        assert [k for k, _, _ in tails] == list(range(len(plan.steps)))
        for k, tail, rest in tails:
            assert tail.goal == sub.goal and rest.steps == plan.steps[k:]
            report = validate(tail, rest)
            assert report.valid, report.describe()
            # A suffix of a shortest plan is a shortest plan: no shorter one from this state.
            assert not any(validate(tail, Plan(rest.steps[j:])).valid for j in range(1, len(rest)))
    made = problem_examples(
        domain, n, TRAIN_SEED_BASE, 1, ("plan",), heldout=None, plan_data=V2_DATA
    )
    plan_count = sum(len(p.steps) for _, p in subs)
    assert len(made.examples) >= plan_count  # n <= 3 adds the whole problem's suffixes
    hashes = {
        content_hash(t.domain_name, t.init, t.goal) for s, p in subs for _, t, _ in suffixes(s, p)
    }
    assert hashes <= {ex.content for ex in made.examples}
    assert all(prompt_matches(V2, ex.messages[0].content) for ex in made.examples)


def test_v2_training_never_includes_an_evaluation_problem_or_sub_problem() -> None:
    """The v1 test, for v2's recipe: every suffix is checked by its own hash."""
    heldout = evaluation_heldout(sub_sizes=[2], sub_domains=["blocksworld-new", "gripper-new"])
    items = training_items({"blocksworld-new": 3, "gripper-new": 3}, [2], 0)
    made = list(generate_problem_examples(items, heldout, plan_data=V2_DATA))
    skipped = sum((m.skipped for m in made), Skipped())
    examples = [ex for m in made for ex in m.examples]
    assert skipped.problems >= 3 and examples
    trained = {ex.content for ex in examples}
    assert not trained & (heldout.problems | heldout.subproblems)
    assert len(trained) == len(examples)  # deduplicated by content
    # A suffix (k > 0) that is held out drops that example alone, and is counted.
    free = problem_examples(
        "gripper-new", 3, TRAIN_SEED_BASE, 0, ("plan",), heldout=None, plan_data=V2_DATA
    )
    inner = next(ex for ex in free.examples if ex.part % 1000 > 0)
    guard = HeldOut(frozenset(), frozenset({inner.content}), (3,))
    kept = problem_examples(
        "gripper-new", 3, TRAIN_SEED_BASE, 0, ("plan",), heldout=guard, plan_data=V2_DATA
    )
    assert inner.content not in {ex.content for ex in kept.examples}
    assert kept.skipped.subproblems >= 1
    assert len(kept.examples) == len(free.examples) - kept.skipped.subproblems


def test_plan_examples_are_deduplicated_by_content_across_problems() -> None:
    made = problem_examples(
        "gripper-new", 2, TRAIN_SEED_BASE, 0, ("plan",), heldout=None, plan_data=V2_DATA
    )
    (first, dropped_first), (second, dropped) = list(unique_plans([made, made]))
    assert dropped_first == 0 and first.examples == made.examples
    assert second.examples == () and dropped == len(made.examples)


def test_the_recipe_is_checked() -> None:
    with pytest.raises(ConfigError, match="unknown plan prompt"):
        PlanData("plan_policy_v9")
    with pytest.raises(ConfigError, match="unknown subgoal mode"):
        PlanData(V2, "clever")
    assert not PlanData().dedupe and V2_DATA.dedupe


def test_policy_data_writes_v2_examples_and_train_refuses_another_prompt(tmp_path: Path) -> None:
    out = tmp_path / "v2.jsonl"
    base = [sys.executable, "-m", "nsplan", "policy"]
    data = ["--domains", "gripper-new", "--problems", "1", "--sizes", "3", "--secondary", "0"]
    done = subprocess.run(
        [*base, "data", "--out", str(out), "--prompt", V2, *data], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    record = json.loads(done.stdout)
    assert record["plan_data"] == {"prompt": V2, "subgoals": "landmarks", "suffixes": True}
    lines = [json.loads(line) for line in out.read_text().splitlines()]
    assert record["examples"] == len(lines) > 1
    assert all(prompt_matches(V2, ex["messages"][0]["content"]) for ex in lines)
    refused = subprocess.run(
        [*base, "train", "--out", str(tmp_path / "run"), "--examples", str(out), "--tokens", "9"],
        capture_output=True,
        text=True,
    )
    assert refused.returncode == 2 and "not written in --prompt plan_policy_v1" in refused.stderr
    assert not (tmp_path / "run").exists()


class _V2Identity:
    """A scripted model that says its adapter learned ``plan_policy_v2`` (as a manifest does)."""

    def __init__(self, inner: object) -> None:
        self._inner = inner

    @property
    def identity(self) -> object:
        from nsplan.llm import ModelIdentity

        return ModelIdentity("scripted", "scripted", plan_prompt=V2)

    def __getattr__(self, name: str) -> object:
        return getattr(self._inner, name)


def test_the_mcts_planner_sends_v2_to_a_model_trained_on_it() -> None:
    from mcts.mcts_support import ScriptedModel
    from nsplan.mcts import MCTSPlanner

    tail, false, _ = _partly_reached("gripper-new", 4)
    scripted = ScriptedModel([["(move robot1 room1 room2)"]])
    planner = MCTSPlanner(_V2Identity(scripted), examples=(), fallback=None, ns=1)  # type: ignore[arg-type]
    result = planner.solve(tail, Budget(time_s=30))  # type: ignore[arg-type]
    assert result.details["prompt"] == V2
    sent = scripted.requests[0].messages[0].content
    assert _line(sent, "Reach: ") == " ".join(
        str(lit) for lit in sorted(false, key=lambda lit: canonical_key(lit.atom))
    )


_TRAINING = all(importlib.util.find_spec(m) for m in ("torch", "peft", "transformers", "xllamacpp"))


@pytest.mark.slow
@pytest.mark.embedded
@pytest.mark.skipif(not _TRAINING, reason="needs torch, peft, transformers, xllamacpp")
def test_a_tiny_v2_run_exports_an_adapter_that_is_served_v2(tmp_path: Path) -> None:
    """`policy train --prompt plan_policy_v2` end to end: the manifest and the model say v2."""
    from nsplan.llm import load_adapter, make_model
    from nsplan.policy.example_file import write_examples

    made = problem_examples(
        "gripper-new", 3, TRAIN_SEED_BASE, 0, ("plan",), heldout=None, plan_data=V2_DATA
    )
    examples = tmp_path / "v2.jsonl"
    write_examples(examples, made.examples[:1])  # one step on one short example
    run = tmp_path / "run"
    argv = ["train", "--out", str(run), "--examples", str(examples), "--prompt", V2]
    argv += ["--tokens", "1", "--rank", "2", "--alpha", "4", "--threads", "1"]
    done = subprocess.run(
        [sys.executable, "-m", "nsplan", "policy", *argv], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["prompt"] == V2 and manifest["train"]["prompt"] == V2
    assert load_adapter(run).prompt == V2
    model = make_model(f"embedded?adapter={run}&threads=1")
    assert model.identity.plan_prompt == V2
    assert make_model("embedded?threads=1").identity.plan_prompt == V2  # the shipped default
    v1 = make_model("embedded?adapter=smollm2-plan-v1&threads=1")
    assert v1.identity.plan_prompt == "plan_policy_v1"
    # A re-export keeps what the training run recorded of itself (its time, its command).
    cmd = [sys.executable, "-m", "nsplan", "policy", "export", str(run)]
    again = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert again.returncode == 0, again.stderr
    kept = json.loads((run / "manifest.json").read_text())
    assert kept["result"] == manifest["result"] and "wall_time_s" in kept["result"]
    assert kept["sha256"] == manifest["sha256"]


def test_an_examples_file_names_every_problem_and_suffix_it_trains_on(tmp_path: Path) -> None:
    """The evaluation holds out what v2's file holds: whole problems by regeneration, suffixes
    by their own hashes; a file other than the manifest's is refused."""
    from nsplan.llm.adapter import file_sha256
    from nsplan.model import problem_hash
    from nsplan.policy.example_file import write_examples
    from nsplan.policy.heldout import examples_training_hashes

    made = problem_examples(
        "gripper-new", 3, TRAIN_SEED_BASE, 1, ("plan",), heldout=None, plan_data=V2_DATA
    )
    path = tmp_path / "examples.jsonl"
    write_examples(path, made.examples)
    problems, contents = examples_training_hashes(path, file_sha256(path))
    assert problems == {problem_hash(load_generated("gripper-new", 3, TRAIN_SEED_BASE, 1))}
    assert contents == {ex.content for ex in made.examples} and len(contents) > 1
    with pytest.raises(ConfigError, match="not the examples file the adapter was trained on"):
        examples_training_hashes(path, "0" * 64)


def test_an_adapter_folder_records_what_it_trained_on_and_a_changed_record_is_refused(
    tmp_path: Path,
) -> None:
    from nsplan.policy.example_file import write_examples
    from nsplan.policy.heldout import (
        TRAINED_FILE,
        adapter_training_hashes,
        examples_training_hashes,
        training_record,
        write_training_record,
    )

    made = problem_examples(
        "gripper-new", 2, TRAIN_SEED_BASE, 0, ("plan",), heldout=None, plan_data=V2_DATA
    )
    examples = tmp_path / "examples.jsonl"
    write_examples(examples, made.examples)
    assert adapter_training_hashes(tmp_path) is None  # no record: nothing is claimed
    sha = write_training_record(tmp_path, training_record(examples))
    (tmp_path / "manifest.json").write_text(json.dumps({"trained_sha256": sha}))
    assert adapter_training_hashes(tmp_path) == examples_training_hashes(examples)
    (tmp_path / TRAINED_FILE).write_bytes(b"\x1f\x8b tampered")
    with pytest.raises(ConfigError, match="does not match its adapter's manifest"):
        adapter_training_hashes(tmp_path)
