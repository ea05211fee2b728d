"""Training data for the offline policy: deterministic, held-out seeds, validating targets."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from nsplan.errors import ConfigError
from nsplan.mcts.sampling import parse_samples, plan_prompt
from nsplan.model import Plan, validate
from nsplan.planners import Budget
from nsplan.policy.data import (
    POLICY_PROMPT,
    TRAIN_SEED_BASE,
    examples_for_problem,
    generate_examples,
    load_generated,
    read_examples,
    subproblems,
    training_items,
    write_examples,
)
from nsplan.policy.train import _batches, _stream


def test_examples_are_deterministic_and_in_the_planner_prompt() -> None:
    first = examples_for_problem("blocksworld-new", 3, TRAIN_SEED_BASE, 0)
    second = examples_for_problem("blocksworld-new", 3, TRAIN_SEED_BASE, 0)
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
    for ex in examples_for_problem(domain, 2, TRAIN_SEED_BASE + 1, 3, ("plan",)):
        steps = ex.target.splitlines()
        assert all(s.startswith("(") and s.endswith(")") for s in steps)
        assert Plan.of(steps).steps  # the target reads back as a plan


def test_training_seeds_are_disjoint_from_the_sweeps() -> None:
    with pytest.raises(ConfigError, match="seed 0 is the sweep"):
        training_items({"gripper-new": 1}, [2], 0, seed=0)
    items = training_items({"gripper-new": 150, "blocksworld-new": 1}, [2, 3], 2)
    assert all(seed >= TRAIN_SEED_BASE for _, _, seed, _, _ in items)
    assert ("gripper-new", 2, TRAIN_SEED_BASE + 1, 49, ("plan",)) in items  # k = 149
    assert items[-1][-1] == ("decompose", "formulate")
    with pytest.raises(ConfigError, match="unknown"):
        training_items({"no-such-domain": 1}, [2], 0)


def test_written_examples_read_back_with_the_same_hash(tmp_path: Path) -> None:
    items = training_items({"gripper-new": 1}, [2], 0)
    count, digest = write_examples(tmp_path / "a.jsonl", generate_examples(items))
    again, digest2 = write_examples(tmp_path / "b.jsonl", generate_examples(items, jobs=2))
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
        "gripper-new",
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
    assert record["examples"] == len(out.read_text().splitlines()) > 0
    bad = subprocess.run(cmd[:-6] + ["--problems", "x"], capture_output=True, text=True)
    assert bad.returncode == 2 and "integer" in bad.stderr


def test_sampled_target_text_parses_as_the_planner_reads_it() -> None:
    """A reply in the target format is read by the planner's own sample parser, step by step."""
    from nsplan.llm import Completion, FinishReason, Sample, Usage

    ex = examples_for_problem("gripper-new", 2, TRAIN_SEED_BASE, 0, ("plan",))[0]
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
        yield from examples_for_problem("gripper-new", 2, TRAIN_SEED_BASE, 0, ("plan",))
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_examples(tmp_path / "x.jsonl", examples())
    assert list(tmp_path.iterdir()) == []
