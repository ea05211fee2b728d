"""``nsplan plan`` refuses, before any work, what used to fail only after planning.

Each case used to plan first: "valid plan" then exit 3 with an internal ``.tmp`` name for an
unwritable output, "no valid plan" (exit 1) for a missing VAL or a portfolio given less time
than its slices need, and a negative seed was taken. Now: exit 2, one line, nothing written.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from nsplan.cli import main

DOMAIN = "tests/data/blocksworld/domain.pddl"
PROBLEM = "tests/data/blocksworld/p01.pddl"
AGENDA = ["--method", "symbolic", "--decomposer", "agenda"]


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--method", "fd", "--time-limit", "8"], "needs a time limit of at least 12 s"),
        ([*AGENDA, "-o", "{tmp}/missing/p.plan"], "-o {tmp}/missing/p.plan: the folder"),
        ([*AGENDA, "-o", "{tmp}"], "is a folder"),
        ([*AGENDA, "--trace", "{tmp}/missing/t.json"], "--trace"),
        ([*AGENDA, "--code", "{tmp}/missing/c.py"], "--code"),
        ([*AGENDA, "--simulate", "{tmp}/a-file"], "is a file, not a folder"),
        ([*AGENDA, "--val", "{tmp}/missing/Validate"], "no such VAL binary"),
        ([*AGENDA, "--seed", "-1"], "--seed must be >= 0"),
        ([*AGENDA, "--max-depth", "-1"], "max-depth=-1 is out of range"),
        (["--method", "mcts", "--ns", "0"], "ns=0 is out of range"),
        (["--method", "mcts", "--temperature", "nan"], "temperature=nan is out of range"),
    ],
)
def test_plan_refuses_before_any_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], needle: str
) -> None:
    """Exit 2, one line naming the problem, no plan printed, nothing new on disk."""
    (tmp_path / "a-file").write_text("x", encoding="utf-8")
    before = sorted(tmp_path.rglob("*"))
    argv = ["plan", DOMAIN, PROBLEM, *(a.replace("{tmp}", str(tmp_path)) for a in extra)]
    assert main(argv) == 2
    captured = capsys.readouterr()
    lines = [line for line in captured.err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("nsplan"), captured.err
    assert needle.replace("{tmp}", str(tmp_path)) in lines[0]
    assert "Traceback" not in captured.err and "valid plan" not in captured.out
    assert sorted(tmp_path.rglob("*")) == before


@pytest.mark.parametrize(
    ("kind", "needle"),
    [
        ("binary-scene", "not UTF-8 text"),  # was a UnicodeDecodeError traceback
        ("empty-goal", "the goal text is empty"),  # was sent to the model
        ("other-domain", "the record is for domain 'gripper-new'"),  # was sent to the model
    ],
)
def test_formulation_inputs_are_checked_before_the_model(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], kind: str, needle: str
) -> None:
    """A scene that is not text, an empty goal, a record of another domain: exit 2 before
    any model call (the spec names a server nobody listens on, so a call would fail)."""
    bw = "src/nsplan/domains/blocksworld_new.pddl"
    scene = tmp_path / "scene.txt"
    scene.write_bytes(b"\xbb\xff\x00garbage" if kind == "binary-scene" else b"A table.")
    if kind == "other-domain":
        assert main(["generate", "gripper-new", "--n", "2", "--out", str(tmp_path)]) == 0
        source = ["--from-json", str(tmp_path / "gripper-new-n02-s0-i000.json")]
    else:
        source = ["--scene", str(scene), "--goal", "  " if kind == "empty-goal" else "stack"]
    capsys.readouterr()
    llm = "openai:nobody?base_url=http://127.0.0.1:9/v1&retries=0"
    assert main(["plan", bw, *source, "--llm", llm, "--time-limit", "30"]) == 2
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and needle in lines[0], err


@pytest.mark.slow
@pytest.mark.parametrize("command", ["plan", "bench"])
def test_sigterm_stops_plan_and_bench_with_one_line(tmp_path: Path, command: str) -> None:
    """SIGTERM during a long Fast Downward search ends ``plan`` and ``bench`` as Ctrl-C does:
    one "interrupted by SIGTERM" line and exit 143 (they used to die silently)."""
    import signal
    import subprocess
    import sys
    import time

    assert main(["generate", "barman-new", "--n", "6", "--out", str(tmp_path)]) == 0
    if command == "plan":
        argv = [
            "plan",
            str(tmp_path / "domain.pddl"),
            str(tmp_path / "barman-new-n06-s0-i000.pddl"),
        ]
        argv += ["--method", "fd", "--time-limit", "120"]
    else:
        argv = ["bench", "--domains", "barman-new", "--n", "6", "--problems", "1"]
        argv += ["--methods", "fd", "--time-limit", "120", "--out", str(tmp_path / "run")]
        argv += ["--no-progress"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "nsplan", *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(6)  # well into the optimal search, which takes minutes here
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "interrupted by SIGTERM" in err and "Traceback" not in err
