"""Training data for the offline policy: deterministic, held out by content, validating targets."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from nsplan.errors import ConfigError
from nsplan.mcts.sampling import parse_samples, plan_prompt
from nsplan.model import Plan, content_hash, problem_hash, validate
from nsplan.planners import Budget
from nsplan.policy.data import (
    POLICY_PROMPT,
    TRAIN_SEED_BASE,
    Skipped,
    TrainingExample,
    generate_examples,
    generate_problem_examples,
    load_generated,
    problem_examples,
    read_examples,
    subproblems,
    training_items,
    write_examples,
)
from nsplan.policy.heldout import (
    HeldOut,
    distinct_heldout,
    evaluation_heldout,
    shipped_training_hashes,
    shipped_training_items,
)
from nsplan.policy.train import _batches, _stream


def test_examples_are_deterministic_and_in_the_planner_prompt() -> None:
    first = problem_examples("blocksworld-new", 3, TRAIN_SEED_BASE, 0, heldout=None).examples
    second = problem_examples("blocksworld-new", 3, TRAIN_SEED_BASE, 0, heldout=None).examples
    assert [e.to_record() for e in first] == [e.to_record() for e in second]
    assert {e.task for e in first} == {"plan", "decompose", "formulate"}
    task = load_generated("blocksworld-new", 3, TRAIN_SEED_BASE, 0)
    subs = subproblems(task, Budget(time_s=30))
    plans = [e for e in first if e.task == "plan" and e.part >= 0]
    assert len(plans) == len(subs) >= 1
    for ex, (sub, _) in zip(plans, subs, strict=True):
        # Exactly the messages the MCTS planner sends for this sub-problem with the policy.
        assert ex.messages == plan_prompt(sub, (), version=POLICY_PROMPT)
        assert "Domain: blocksworld-new" in ex.messages[0].content


@pytest.mark.parametrize("domain", ["blocksworld-new", "gripper-new", "barman-new"])
def test_every_plan_target_validates_on_its_sub_problem(domain: str) -> None:
    task = load_generated(domain, 2, TRAIN_SEED_BASE + 1, 3)
    subs = subproblems(task, Budget(time_s=60))
    assert subs
    state = task.init
    for sub, plan in subs:
        assert sub.init == state  # each starts where the previous sub-plan ended
        report = validate(sub, plan)
        assert report.valid
        state = report.final_state
    assert all(lit.holds(state) for lit in task.goal)
    made = problem_examples(domain, 2, TRAIN_SEED_BASE + 1, 3, ("plan",), heldout=None)
    for ex in made.examples:
        steps = ex.target.splitlines()
        assert all(s.startswith("(") and s.endswith(")") for s in steps)
        assert Plan.of(steps).steps  # the target reads back as a plan


def test_training_items_refuse_the_evaluation_seed() -> None:
    with pytest.raises(ConfigError, match="seed 0 is the sweep"):
        training_items({"gripper-new": 1}, [2], 0, seed=0)
    items = training_items({"gripper-new": 150, "blocksworld-new": 1}, [2, 3], 2)
    assert ("gripper-new", 2, TRAIN_SEED_BASE + 1, 49, ("plan",)) in items  # k = 149
    assert items[-1][-1] == ("decompose", "formulate")
    with pytest.raises(ConfigError, match="unknown"):
        training_items({"no-such-domain": 1}, [2], 0)


def _content_of(ex: TrainingExample) -> str:
    """Recompute an example's (sub-)problem hash from where it came from, not from its record."""
    task = load_generated(ex.domain, ex.n, ex.seed, ex.index)
    if ex.task != "plan" or ex.part < 0:
        return problem_hash(task)
    sub, _ = subproblems(task, Budget(time_s=30))[ex.part]
    return content_hash(sub.domain_name, sub.init, sub.goal)


def test_no_evaluation_problem_or_sub_problem_is_trained_on() -> None:
    """Held out by content: a seed-1000 copy of a seed-0 problem is left out, and counted.

    Blocksworld-new at n = 2 has two problems in all, so its training problems are all
    evaluation problems; Gripper-new's are not, and their sub-problems are checked against
    the evaluation's sub-problems (computed for n = 2 only, to stay fast).
    """
    heldout = evaluation_heldout(sub_sizes=[2], sub_domains=["blocksworld-new", "gripper-new"])
    assert heldout.sub_sizes == (2,) and heldout.subproblems
    items = training_items({"blocksworld-new": 3, "gripper-new": 2}, [2], 1)
    made = list(generate_problem_examples(items, heldout))
    skipped = sum((m.skipped for m in made), Skipped())
    examples = [ex for m in made for ex in m.examples]
    assert skipped.problems >= 3  # every Blocksworld-new one: the exclusion did something
    assert not [ex for ex in examples if ex.domain == "blocksworld-new"]
    assert any(ex.domain == "gripper-new" for ex in examples)
    trained = {_content_of(ex) for ex in examples}
    assert trained == {ex.content for ex in examples}  # each record names its own content
    assert not trained & heldout.problems
    assert not trained & heldout.subproblems
    # Without the held-out set the same items do train on evaluation problems.
    unguarded = generate_examples(items, None)
    assert {ex.content for ex in unguarded} & heldout.problems


def test_a_held_out_sub_problem_drops_only_its_plan_example() -> None:
    task = load_generated("gripper-new", 2, TRAIN_SEED_BASE, 0)
    subs = subproblems(task, Budget(time_s=30))
    assert len(subs) >= 2
    first = content_hash(task.domain_name, subs[0][0].init, subs[0][0].goal)
    heldout = HeldOut(problems=frozenset(), subproblems=frozenset({first}), sub_sizes=(2,))
    made = problem_examples("gripper-new", 2, TRAIN_SEED_BASE, 0, ("plan",), heldout=heldout)
    free = problem_examples("gripper-new", 2, TRAIN_SEED_BASE, 0, ("plan",), heldout=None)
    assert made.skipped == Skipped(subproblems=1)
    assert [ex.part for ex in made.examples] == [ex.part for ex in free.examples if ex.part != 0]
    assert first not in {ex.content for ex in made.examples}
    assert made.problem == problem_hash(task)


def test_written_examples_read_back_with_the_same_hash(tmp_path: Path) -> None:
    items = training_items({"gripper-new": 1}, [2], 0)
    count, digest = write_examples(tmp_path / "a.jsonl", generate_examples(items, None))
    again, digest2 = write_examples(tmp_path / "b.jsonl", generate_examples(items, None, jobs=2))
    assert count == again > 0 and digest == digest2
    back = read_examples(tmp_path / "a.jsonl")
    assert [e.to_record() for e in back] == [
        json.loads(line) for line in (tmp_path / "a.jsonl").read_text().splitlines()
    ]


def test_stream_gives_each_task_its_token_share() -> None:
    lengths = [100] * 50 + [1000] * 10
    tasks = ["plan"] * 50 + ["decompose"] * 10
    stream = _stream(lengths, tasks, {"plan": 0.8, "decompose": 0.2}, seed=3)
    picked = [next(stream) for _ in range(2000)]
    tokens = {t: sum(lengths[i] for i in picked if tasks[i] == t) for t in ("plan", "decompose")}
    share = tokens["decompose"] / sum(tokens.values())
    assert 0.15 < share < 0.25
    again = _stream(lengths, tasks, {"plan": 0.8, "decompose": 0.2}, seed=3)
    assert [next(again) for _ in range(2000)] == picked  # a pure function of the seed
    batches = _batches(iter(picked), lengths, batch_tokens=1500)
    for _ in range(30):
        batch = next(batches)
        assert max(lengths[i] for i in batch) * len(batch) <= 1500 or len(batch) == 1


def test_policy_data_command_writes_examples(tmp_path: Path) -> None:
    out = tmp_path / "ex.jsonl"
    cmd = [
        sys.executable,
        "-m",
        "nsplan",
        "policy",
        "data",
        "--out",
        str(out),
        "--domains",
        "gripper-new,blocksworld-new",
        "--problems",
        "1",
        "--sizes",
        "2",
        "--secondary",
        "0",
    ]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    record = json.loads(done.stdout)
    lines = out.read_text().splitlines()
    assert record["examples"] == len(lines) > 0
    # Blocksworld-new's n = 2 problem is an evaluation problem: skipped, and said so.
    assert record["skipped"] == {"problems": 1, "subproblems": 0}
    assert "held out: 1 training problem" in done.stderr
    assert {json.loads(line)["domain"] for line in lines} == {"gripper-new"}
    assert record["heldout"]["sub_sizes"] == [2] and record["heldout"]["subproblems"] > 0
    bad = subprocess.run(cmd[:-6] + ["--problems", "x"], capture_output=True, text=True)
    assert bad.returncode == 2 and "integer" in bad.stderr


def test_sampled_target_text_parses_as_the_planner_reads_it() -> None:
    """A reply in the target format is read by the planner's own sample parser, step by step."""
    from nsplan.llm import Completion, FinishReason, Sample, Usage

    made = problem_examples("gripper-new", 2, TRAIN_SEED_BASE, 0, ("plan",), heldout=None)
    ex = made.examples[0]
    task = load_generated("gripper-new", 2, TRAIN_SEED_BASE, 0)
    sub = subproblems(task, Budget(time_s=30))[0][0]
    sample = Sample(0, ex.target, (), FinishReason.STOP)
    completion = Completion((sample,), Usage(0, 0, 0.0), "scripted")
    plans, _ = parse_samples(sub, completion)
    assert [str(s.step) for s in plans[0].steps] == ex.target.splitlines()


def test_policy_export_without_a_checkpoint_is_refused(tmp_path: Path) -> None:
    cmd = [sys.executable, "-m", "nsplan", "policy", "export", str(tmp_path)]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert done.returncode == 2 and "holds no checkpoint" in done.stderr
    assert not (tmp_path / "adapter.gguf").exists()


def test_policy_export_reads_the_examples_before_writing_anything(tmp_path: Path) -> None:
    # Before, a garbage --examples file was read only after the checkpoint had been
    # re-exported into DIR (here the missing safetensors file failed first, unnamed).
    (tmp_path / "checkpoint").mkdir()
    state = {"config": {"alpha": 16}, "tokens": 10, "step": 1, "loss": 1.0}
    (tmp_path / "checkpoint" / "state.json").write_text(json.dumps(state))
    garbage = tmp_path / "garbage.jsonl"
    garbage.write_bytes(b"\xff\xfe\x00garbage")
    cmd = [sys.executable, "-m", "nsplan", "policy", "export", str(tmp_path)]
    done = subprocess.run(
        [*cmd, "--examples", str(garbage)], capture_output=True, text=True, check=False
    )
    assert done.returncode == 2 and "cannot read" in done.stderr, done.stderr
    assert "Traceback" not in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["checkpoint", "garbage.jsonl"]


def test_policy_commands_name_bad_input(tmp_path: Path) -> None:
    garbage = tmp_path / "garbage.jsonl"
    garbage.write_bytes(b"\xff\xfe\x00garbage")
    wrong = tmp_path / "wrong.jsonl"
    wrong.write_text('{"a": 1}\n')
    base = [sys.executable, "-m", "nsplan", "policy"]
    cases = [
        (["train", "--out", str(tmp_path / "o"), "--examples", str(garbage)], "cannot read"),
        (["train", "--out", str(tmp_path / "o"), "--examples", str(wrong)], "wrong.jsonl:1"),
        (["train", "--out", str(tmp_path / "o"), "--tokens", "-5"], "must be positive"),
        (["train", "--out", str(garbage)], "is a file"),
        (["data", "--out", str(tmp_path / "no" / "x.jsonl")], "does not exist"),
        (["data", "--out", str(tmp_path)], "is a folder"),
    ]
    for argv, message in cases:
        done = subprocess.run(base + argv, capture_output=True, text=True, check=False)
        assert done.returncode == 2 and message in done.stderr, (argv, done.stderr)
        assert "Traceback" not in done.stderr
    assert not (tmp_path / "o").exists()  # refused before anything was made


def test_interrupted_example_writing_leaves_no_file(tmp_path: Path) -> None:
    def examples():  # type: ignore[no-untyped-def]
        yield from problem_examples(
            "gripper-new", 2, TRAIN_SEED_BASE, 0, ("plan",), heldout=None
        ).examples
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_examples(tmp_path / "x.jsonl", examples())
    assert list(tmp_path.iterdir()) == []


def test_the_evaluation_picks_distinct_problems_the_shipped_adapter_never_saw() -> None:
    """Blocksworld-new n = 2 has none (both problems trained on); n = 3 has fewer than 30."""
    trained = shipped_training_hashes()
    assert len(shipped_training_items()) == 630  # 40 + 40 + 25 problems x sizes 2..7
    assert distinct_heldout("blocksworld-new", 2, 3, trained) == []
    picked = distinct_heldout("blocksworld-new", 3, 30, trained)
    hashes = [h for _, h in picked]
    assert 0 < len(picked) < 30 and len(set(hashes)) == len(hashes)
    assert not set(hashes) & trained
    for index, digest in picked[:3]:
        assert problem_hash(load_generated("blocksworld-new", 3, 0, index)) == digest
    assert [i for i, _ in distinct_heldout("gripper-new", 8, 3, trained)] == [0, 1, 2]


@pytest.mark.parametrize(
    ("domain", "kind", "extra"),
    [("blocksworld-new", "block", 0), ("gripper-new", "ball", 0), ("barman-new", "shot", 1)],
)
def test_a_sub_problem_state_fixes_its_size(domain: str, kind: str, extra: int) -> None:
    """Why held-out sub-problems are computed for the training sizes only (``heldout``).

    Every state names all n blocks, balls or n + 1 shots, so sub-problems of different
    sizes never share a hash.
    """
    for n in (2, 3):
        task = load_generated(domain, n, 0, 1)
        for sub, _ in subproblems(task, Budget(time_s=30)):
            named = {arg for _, args in sub.init for arg in args}
            assert len({o for o, t in task.objects.items() if t == kind} & named) == n + extra
