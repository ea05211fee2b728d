"""``nsplan plan --time-limit`` bounds formulation too, and a terminal sees the model's progress."""

from __future__ import annotations

import io
import json
import time
from pathlib import Path

import pytest

from nsplan.cli.main import main
from nsplan.cli.output import ModelProgress, is_terminal
from nsplan.domains import get_domain
from nsplan.llm import Progress


class _Terminal(io.StringIO):
    """A StringIO that says it is a terminal, as stderr in an interactive shell does."""

    def isatty(self) -> bool:
        return True


@pytest.mark.embedded
@pytest.mark.slow
def test_formulation_past_the_time_limit_is_stopped(tmp_path: Path) -> None:
    """Blocksworld-new n=10 cannot be formulated in 4 s by SmolLM2 on one thread: the run ends
    with exit 1 near the limit (unbounded, it ran for more than 900 s), names the stage and the
    limit in one line, writes no plan file, and its trace (written whole) says why.

    The wall-clock bound is generous on purpose: the deadline can stop the model only between
    prompt batches (1 to 2.5 s each on one thread, more on a loaded CI machine; a first CI run
    took 8.3 s for the 4 s limit), and model loading cannot be interrupted at all."""
    dom = get_domain("blocksworld-new")
    problem = dom.generate(n=10, seed=0, index=0)
    (tmp_path / "domain.pddl").write_text(dom.domain_pddl)
    (tmp_path / "p.json").write_text(
        json.dumps({"scene": problem.scene_text, "goal": problem.goal_text})
    )
    plan, trace = tmp_path / "p.plan", tmp_path / "trace.json"
    out, err = io.StringIO(), io.StringIO()
    limit = 4.0
    start = time.monotonic()
    code = main(
        [
            "plan",
            str(tmp_path / "domain.pddl"),
            "--from-json",
            str(tmp_path / "p.json"),
            "--llm",
            "embedded?threads=1",
            "--time-limit",
            str(limit),
            "-o",
            str(plan),
            "--trace",
            str(trace),
        ],
        out,
        err,
    )
    took = time.monotonic() - start
    assert code == 1, (out.getvalue(), err.getvalue())
    assert took < limit + 30.0, f"a {limit:g} s limit took {took:.1f} s"
    lines = [line for line in out.getvalue().splitlines() if "time limit" in line]
    assert len(lines) == 1 and lines[0].startswith("formulation failed: time limit of 4 s")
    assert "tokens" in lines[0]
    assert not plan.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["domain.pddl", "p.json", "trace.json"]
    record = json.loads(trace.read_text())
    assert record["verdict"]["failure_stage"] == "formulation"
    assert record["formulation"]["time_limit_reached"] is True
    assert record["formulation"]["attempts"][-1]["finish_reason"] == "time"
    assert "\x1b" not in err.getvalue(), "no control codes when stderr is not a terminal"


def test_progress_line_names_the_stage_tokens_and_seconds() -> None:
    """The line says what the model is doing: reading the prompt, then tokens and seconds."""
    now = [100.0]
    line = ModelProgress(_Terminal(), clock=lambda: now[0])
    line(Progress("formulation", 0, prompt_done=256, prompt_total=1462))
    now[0] = 141.2
    assert line.line() == "nsplan plan: formulating the problem ... reading prompt 256/1462, 41 s"
    line(Progress("formulation", 312))
    assert line.line() == "nsplan plan: formulating the problem ... 312 tokens, 41 s"
    line(Progress("mcts-sampling", 40, samples_done=2, samples=5))  # a new stage: new clock
    now[0] = 144.2
    assert line.line() == "nsplan plan: sampling plans ... 40 tokens, 2/5 samples, 3 s"


def test_progress_is_drawn_on_a_terminal_only() -> None:
    """A terminal gets the live line; a file or pipe is never a terminal."""
    assert is_terminal(_Terminal()) and not is_terminal(io.StringIO())
    term = _Terminal()
    line = ModelProgress(term, refresh_hz=20)
    line.start("formulating the problem")
    line(Progress("formulation", 7))
    time.sleep(0.3)
    line.stop()
    assert "formulating the problem ... 7 tokens" in term.getvalue()
