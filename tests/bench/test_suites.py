"""Problem suites from files: PlanBench's instance folders through the same harness (issue 23)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from nsplan.bench import BenchConfig, LocalExecutor, read_records, run_sweep
from nsplan.bench.suites import parse_suite
from nsplan.cli import main
from nsplan.errors import ConfigError
from support import DATA

PLANBENCH = DATA / "planbench" / "blocksworld"


def test_a_domain_folder_gives_its_evaluated_set() -> None:
    """The domain folder means PlanBench's evaluated set, generated_basic, sized by objects."""
    suite = parse_suite(f"planbench:{PLANBENCH}")
    assert suite.label == "planbench-blocksworld"
    assert [p.index for p in suite.problems] == [1, 2, 3, 4, 5, 6, 7, 8, 445, 446]
    assert suite.sizes() == (4, 5)
    assert all(Path(p.path).parent.name == "generated_basic" for p in suite.problems)
    # PlanBench's 4-operator Blocksworld is IPC's, up to variable names and conjunct order.
    assert suite.benchmark == "blocksworld"


def test_an_instance_folder_and_an_obfuscated_domain() -> None:
    """An instance folder names its set in the label; Mystery Blocksworld is no benchmark."""
    generated = parse_suite(f"planbench:{PLANBENCH / 'generated'}")
    assert generated.label == "planbench-blocksworld-generated"
    assert [p.n for p in generated.problems] == [8, 7]
    mystery = parse_suite(f"planbench:{PLANBENCH / 'mystery'}")
    assert mystery.label == "planbench-mystery" and mystery.benchmark is None


def _copy(tmp_path: Path) -> Path:
    folder = tmp_path / "blocksworld"
    shutil.copytree(PLANBENCH, folder)
    return folder


def test_folders_in_other_layouts_are_refused_with_the_reason(tmp_path: Path) -> None:
    """No domain file, no instances, two sets without the evaluated one, a bad kind."""
    cases = {
        "plenbench:x": "KIND:DIR",
        f"planbench:{tmp_path / 'missing'}": "no such folder",
        f"planbench:{tmp_path}": "not PlanBench's layout",
    }
    only_instances = tmp_path / "loose"
    shutil.copytree(PLANBENCH / "generated", only_instances)
    cases[f"planbench:{only_instances}"] = "no generated_domain.pddl"
    two_sets = _copy(tmp_path)
    shutil.rmtree(two_sets / "generated_basic")
    shutil.copytree(PLANBENCH / "generated", two_sets / "other")
    cases[f"planbench:{two_sets}"] = "name one instance folder"
    for text, words in cases.items():
        with pytest.raises(ConfigError, match=words):
            parse_suite(text)


def test_a_malformed_instance_is_named_before_any_run(tmp_path: Path) -> None:
    """One broken file refuses the suite, naming the file; no run directory is made."""
    folder = _copy(tmp_path)
    (folder / "generated_basic" / "instance-3.pddl").write_text("(define (problem x)")
    with pytest.raises(ConfigError, match="instance-3.pddl"):
        parse_suite(f"planbench:{folder}")
    run = tmp_path / "run"
    code = main(["bench", "--suite", f"planbench:{folder}", "--methods", "fd", "--out", str(run)])
    assert code == 2 and not run.exists()
    code = main(["bench", "--suite", f"planbench:{folder}", "--domains", "gripper-new"] + [
        "--methods", "fd", "--out", str(run)
    ])  # fmt: skip
    assert code == 2 and not run.exists()


def test_a_generated_sweep_keeps_its_configuration_hash() -> None:
    """Suites add to the item configuration only when used: old run folders still resume."""
    config = BenchConfig.build(domains="gripper-new", ns="2", problems=1, methods="fd")
    assert "suite" not in config.item_config()
    assert config.items()[0].problem_pddl is None


def test_sizes_and_problems_select_from_the_suite() -> None:
    """``--n`` keeps the sizes it names, ``--problems`` the first files of each size."""
    config = BenchConfig.build(
        domains=None, ns="5", problems=1, methods="fd", suite=f"planbench:{PLANBENCH}"
    )
    assert [i.key for i in config.items()] == ["planbench-blocksworld/n05/i445/fd"]
    with pytest.raises(ConfigError, match="has sizes"):
        BenchConfig.build(
            domains=None, ns="9", problems=None, methods="fd", suite=f"planbench:{PLANBENCH}"
        )


@pytest.mark.slow
def test_a_planbench_sweep_records_resumes_and_reports(tmp_path: Path) -> None:
    """The suite runs through the same records, resume and report as generated problems."""
    args = ["bench", "--suite", f"planbench:{PLANBENCH}", "--n", "4", "--problems", "3"]
    args += ["--methods", "fd:alias=lama-first,symbolic:decomposer=agenda", "--no-progress"]
    run = tmp_path / "run"
    assert main([*args, "--out", str(run), "--time-limit", "30"]) == 0
    records = read_records(run / "results.jsonl")
    assert len(records) == 6 and all(r["success"] for r in records), records
    suite = parse_suite(f"planbench:{PLANBENCH}")
    by_index = {p.index: p for p in suite.problems}
    for r in records:
        problem = by_index[r["index"]]
        assert r["problem_file"] == problem.path and r["problem_hash"] == problem.problem_hash
        assert r["problem"] == f"planbench-blocksworld/instance-{r['index']}"
    run_json = json.loads((run / "run.json").read_text())
    assert run_json["suite"]["benchmark"] == "blocksworld"
    assert run_json["distinct_problems"] == [
        {"domain": "planbench-blocksworld", "n": 4, "asked": 3, "distinct": 3}
    ]
    # The same command again runs nothing; one more size extends the run.
    summary = run_sweep(
        BenchConfig.build(
            domains=None,
            ns="4,5",
            problems=3,
            methods="fd:alias=lama-first,symbolic:decomposer=agenda",
            suite=f"planbench:{PLANBENCH}",
            time_limit_s=30.0,
        ),
        run,
        LocalExecutor(),
    )
    assert summary.skipped == 6 and summary.ran == 4 and summary.succeeded == 10
    assert main(["report", str(run)]) == 0
    table = (run / "report" / "table.md").read_text()
    assert "| planbench-blocksworld | 5 | symbolic:decomposer=agenda | 2 |" in table


@pytest.mark.slow
def test_an_unrecognised_domain_runs_the_methods_that_need_no_examples(tmp_path: Path) -> None:
    """Mystery Blocksworld has no shipped material; the symbolic methods plan it all the same."""
    config = BenchConfig.build(
        domains=None,
        ns=None,
        problems=None,
        methods="fd:alias=lama-first,symbolic:decomposer=agenda",
        suite=f"planbench:{PLANBENCH / 'mystery'}",
        time_limit_s=30.0,
    )
    run_sweep(config, tmp_path / "run", LocalExecutor())
    records = read_records(tmp_path / "run" / "results.jsonl")
    assert len(records) == 6 and all(r["success"] for r in records), records
