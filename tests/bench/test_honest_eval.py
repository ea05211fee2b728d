"""The sweep measures what the paper measured: pure success of the model, the model that ran.

A scripted model (a real OpenAI-compatible server on 127.0.0.1 that answers every request
with ``(fly-to-the-moon now)``) runs through ``nsplan bench`` and ``nsplan report``: the
model methods must show no pure success, in the records, the table and the figure's data,
while the Symbolic LLM planner (Fast Downward per subgoal) still finds valid plans.
"""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from llm.llm_stub import Behaviour, StubServer
from nsplan.bench import BenchConfig, aggregate, read_records
from nsplan.cli import main

GARBAGE = "(fly-to-the-moon now)"
METHODS = "mcts:ns=2,mcts-nodecomp:ns=2,cot,symbolic:planner=fd,mcts:fallback=symbolic,ns=2"


@pytest.fixture(scope="module")
def garbage_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """One bench run of every model method with the scripted model named by $NSPLAN_LLM."""
    run_dir = tmp_path_factory.mktemp("honest") / "run"
    with StubServer(Behaviour(reply=GARBAGE)) as server, pytest.MonkeyPatch.context() as mp:
        spec = f"openai:stub-model?base_url={server.url}&retries=0"
        mp.setenv("NSPLAN_LLM", spec)  # no --llm: the records must still name this model
        mp.setenv("OPENAI_API_KEY", "test-key")
        code = main(
            [
                "bench",
                "--domains",
                "gripper-new",
                "--n",
                "2",
                "--problems",
                "1",
                "--methods",
                METHODS,
                "--time-limit",
                "60",
                "--cache-mode",
                "off",
                "--out",
                str(run_dir),
                "--no-progress",
                "--report",
            ]
        )
        assert code == 0
        assert server.seen.generation_bodies(), "the scripted model was never asked"
    return run_dir, spec


def _records(run: tuple[Path, str]) -> dict[str, dict[str, object]]:
    return {str(r["method"]): r for r in read_records(run[0] / "results.jsonl")}


@pytest.mark.slow
def test_garbage_model_has_no_pure_success_in_records(garbage_run: tuple[Path, str]) -> None:
    """mcts, mcts-nodecomp and cot fail purely; the fallback variant is assisted, not pure;
    symbolic with Fast Downward per subgoal still validates (its decomposition falls back
    to the undivided goal)."""
    records = _records(garbage_run)
    for label in ("mcts:ns=2", "mcts-nodecomp:ns=2", "cot"):
        r = records[label]
        assert r["plans_with_model"] is True
        assert r["pure_success"] is False and r["success"] is False, r
    assisted = records["mcts:fallback=symbolic,ns=2"]
    assert assisted["success"] is True and assisted["pure_success"] is False
    assert assisted["assisted_success"] is True
    solved_by = assisted["solved_by"]
    assert isinstance(solved_by, dict) and solved_by["model"] == 0 and solved_by["fallback"] >= 1
    symbolic = records["symbolic:planner=fd"]
    assert symbolic["success"] is True and symbolic["plans_with_model"] is False
    assert symbolic["pure_success"] is None  # not a model planner: no pure/assisted split


@pytest.mark.slow
def test_paper_defaults_are_recorded_in_full(garbage_run: tuple[Path, str]) -> None:
    """Every record carries every resolved parameter: plain ``mcts`` is the paper's."""
    params = _records(garbage_run)["mcts:ns=2"]["method_params"]
    assert isinstance(params, dict)
    assert params["fallback"] == "none" and params["resample_rounds"] == 0
    assert params["temperature"] == 0.0 and params["max_depth"] == 0
    assert params["ns"] == 2 and params["eliminate"] is False


@pytest.mark.slow
def test_records_name_the_model_and_count_every_call(garbage_run: tuple[Path, str]) -> None:
    """Without --llm, $NSPLAN_LLM is the model that ran, and every call is counted: the
    LLM decomposer's through the harness too (it used to record 0 calls)."""
    run_dir, spec = garbage_run
    records = _records(garbage_run)
    for label, r in records.items():
        assert r["llm"] == spec, label
        assert r["llm_adapter"] is None
        identity = r["llm_identity"]
        assert isinstance(identity, dict) and identity["backend"] == "openai"
    symbolic = records["symbolic:planner=fd"]
    stages = symbolic["llm_stages"]
    assert isinstance(stages, dict) and list(stages) == ["decomposition"]
    # The decomposer asked, and re-asked once after the garbage answer.
    assert symbolic["llm_calls"] == stages["decomposition"]["calls"] == 2
    for label in ("mcts:ns=2", "mcts-nodecomp:ns=2", "cot"):
        r = records[label]
        assert isinstance(r["llm_calls"], int) and r["llm_calls"] >= 1, label
        assert isinstance(r["prompt_tokens"], int) and r["prompt_tokens"] >= 7 * r["llm_calls"]
        assert isinstance(r["completion_tokens"], int) and r["completion_tokens"] > 0


@pytest.mark.slow
def test_report_table_and_figure_data_show_pure_success(garbage_run: tuple[Path, str]) -> None:
    """The table's pure column is 0 % for the model methods; the figure draws pure success."""
    run_dir, _ = garbage_run
    rows = {
        row["method"]: row
        for row in csv.DictReader((run_dir / "report" / "table.csv").open(encoding="utf-8"))
    }
    for label in ("mcts:ns=2", "mcts-nodecomp:ns=2", "cot", "mcts:fallback=symbolic,ns=2"):
        assert rows[label]["pure_success_rate"] == "0.0", rows[label]
    assert rows["mcts:fallback=symbolic,ns=2"]["success_rate"] == "1.0"
    assert rows["symbolic:planner=fd"]["success_rate"] == "1.0"
    cells = {c.method: c for c in aggregate(read_records(run_dir / "results.jsonl"))}
    assert cells["mcts:fallback=symbolic,ns=2"].headline_rate == 0.0  # what the figure draws
    assert cells["symbolic:planner=fd"].headline_rate == 1.0
    table = (run_dir / "report" / "table.md").read_text(encoding="utf-8")
    assert "| mcts:fallback=symbolic,ns=2 | 1 | 1 | 100% (1/1) | 0% (0/1) | 100% (1/1) |" in table
    assert (run_dir / "report" / "figure.png").stat().st_size > 0


def test_model_spec_is_resolved_in_the_parent(monkeypatch: pytest.MonkeyPatch) -> None:
    """No --llm and no $NSPLAN_LLM: model items name ``embedded`` and the shipped adapter;
    an item whose method asks no model names none."""
    monkeypatch.delenv("NSPLAN_LLM", raising=False)
    config = BenchConfig.build(
        domains="gripper-new", ns="2", problems=1, methods="fd,mcts,symbolic:decomposer=agenda"
    )
    items = {i.method.label: i for i in config.items()}
    assert items["mcts"].llm == "embedded"
    adapter = items["mcts"].llm_adapter
    assert adapter is not None and adapter.startswith("smollm2-plan-v2@")
    assert items["fd"].llm is None and items["fd"].llm_adapter is None
    assert items["symbolic:decomposer=agenda"].llm is None
    monkeypatch.setenv("NSPLAN_LLM", "embedded?adapter=none")
    again = BenchConfig.build(domains="gripper-new", ns="2", problems=1, methods="mcts")
    assert again.items()[0].llm == "embedded?adapter=none"
    assert again.items()[0].llm_adapter is None
    assert again.config_hash != config.config_hash


@pytest.mark.slow
def test_plan_summary_says_assisted_not_pure(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """``nsplan plan --method mcts --fallback symbolic`` with the garbage model gives a valid
    plan that the summary calls assisted; the paper's defaults give no valid plan."""
    assert main(["generate", "gripper-new", "--n", "2", "--out", str(tmp_path)]) == 0
    domain, problem = tmp_path / "domain.pddl", tmp_path / "gripper-new-n02-s0-i000.pddl"
    monkeypatch.setenv("OPENAI_API_KEY", "test-key")
    with StubServer(Behaviour(reply=GARBAGE)) as server:
        spec = f"openai:stub-model?base_url={server.url}&retries=0"
        base = ["plan", str(domain), str(problem), "--method", "mcts", "--llm", spec]
        base += ["--decomposer", "agenda", "--ns", "2"]
        capsys.readouterr()
        assert main([*base, "--fallback", "symbolic"]) == 0
        out = capsys.readouterr().out
        assert "valid plan" in out and "assisted, not pure" in out and "0 by the model" in out
        assert main(base) == 1
        out = capsys.readouterr().out
        assert "no valid plan" in out and "pure" not in out


def test_lost_runs_still_name_their_problem() -> None:
    """A run recorded by the parent (timeout, crash) carries the problem's content hash and
    whether its method plans with the model, so the report counts it like the others."""
    from nsplan.bench.work import failure_record
    from nsplan.domains import get_domain
    from nsplan.model import problem_hash
    from nsplan.pddl import parse_task

    config = BenchConfig.build(domains="blocksworld-new", ns="2", problems=3, methods="mcts")
    hashes = set()
    for item in config.items():
        record = failure_record(item, "timeout", "killed", "timeout", 1.0)
        domain = get_domain(item.domain)
        text = domain.generate(item.n, item.seed, item.index).problem_pddl
        assert record["problem_hash"] == problem_hash(parse_task(domain.domain_pddl, text))
        assert record["plans_with_model"] is True and record["method_params"]["ns"] == 5
        hashes.add(record["problem_hash"])
    assert len(hashes) == 2  # Blocksworld-new n = 2 has two problems in all


@pytest.mark.slow
def test_a_runs_time_limit_bounds_its_model_calls(tmp_path: Path) -> None:
    """A model that stalls 6 s is cut at the run's 2 s limit inside the worker: the record
    comes from the worker, well before the stall ends (it used to wait the stall out)."""
    run_dir = tmp_path / "run"
    with StubServer(Behaviour(reply=GARBAGE, delay_s=6.0)) as server:
        spec = f"openai:stub-model?base_url={server.url}&retries=0"
        with pytest.MonkeyPatch.context() as mp:
            mp.setenv("OPENAI_API_KEY", "test-key")
            config = BenchConfig.build(
                domains="gripper-new",
                ns="2",
                problems=1,
                methods="cot",
                llm=spec,
                time_limit_s=2.0,
                cache_mode="off",
            )
            from nsplan.bench import LocalExecutor, run_sweep

            run_sweep(config, run_dir, LocalExecutor(jobs=1))
    (record,) = read_records(run_dir / "results.jsonl")
    assert record["success"] is False
    assert record["failure_stage"] not in ("timeout", "worker"), record  # not killed
    assert record["time_total_s"] < 4.5, record["time_total_s"]


@pytest.mark.slow
def test_bench_says_and_records_how_many_problems_are_distinct(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Blocksworld-new n = 2 has two problems: asking for 3 says so, run.json and the
    report's table count 2 distinct problems under 3 runs."""
    import json

    run_dir = tmp_path / "run"
    argv = ["bench", "--domains", "blocksworld-new", "--n", "2", "--problems", "3"]
    argv += ["--methods", "fd:alias=lama-first", "--out", str(run_dir), "--no-progress"]
    assert main([*argv, "--report"]) == 0
    out = capsys.readouterr().out
    assert "note: blocksworld-new n=2: 2 distinct problems among the 3 asked" in out
    run = json.loads((run_dir / "run.json").read_text(encoding="utf-8"))
    assert run["distinct_problems"] == [
        {"domain": "blocksworld-new", "n": 2, "asked": 3, "distinct": 2}
    ]
    table = (run_dir / "report" / "table.md").read_text(encoding="utf-8")
    assert "| blocksworld-new | 2 | fd:alias=lama-first | 3 | 2 | 100% (3/3) |" in table


def test_the_paper_preset_gives_the_decomposition_the_whole_budget() -> None:
    """nsplan's symbolic bounds the LLM decomposition to a share of the limit (then plans
    the undivided goal); the preset's Symbolic LLM planner does not, as in the paper."""
    from nsplan.bench.config import PRESETS
    from nsplan.domains import get_domain
    from nsplan.pddl import parse_task
    from nsplan.pipeline.methods import PAPER_SYMBOLIC, make_method
    from nsplan.planners import Budget

    assert PAPER_SYMBOLIC in PRESETS["paper"]["methods"]
    domain = get_domain("gripper-new")
    task = parse_task(domain.domain_pddl, domain.generate(2, 0, 0).problem_pddl)
    shares = {}
    for spec in (PAPER_SYMBOLIC + ",decomposer=agenda", "symbolic:decomposer=agenda"):
        result = make_method(spec).solve(task, Budget(time_s=60))
        assert result.solved
        shares[spec] = result.details["trace"]["budget"]["decomposition_share"]
    assert shares == {
        PAPER_SYMBOLIC + ",decomposer=agenda": None,
        "symbolic:decomposer=agenda": 0.25,
    }


@pytest.mark.slow
def test_cot_summary_names_its_failed_stage(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A CoT plan that does not validate is a failure at planning (it said "None")."""
    assert main(["generate", "gripper-new", "--n", "2", "--out", str(tmp_path)]) == 0
    monkeypatch.setenv("OPENAI_API_KEY", "test-key")
    with StubServer(Behaviour(reply=GARBAGE)) as server:
        spec = f"openai:stub-model?base_url={server.url}&retries=0"
        argv = [
            "plan",
            str(tmp_path / "domain.pddl"),
            str(tmp_path / "gripper-new-n02-s0-i000.pddl"),
        ]
        capsys.readouterr()
        assert main([*argv, "--method", "cot", "--llm", spec]) == 1
    out = capsys.readouterr().out
    assert "failed stage: planning: plan invalid: step 1 (fly-to-the-moon now)" in out, out
