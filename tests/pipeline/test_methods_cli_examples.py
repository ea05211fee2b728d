"""make_method's registry, the ``nsplan plan`` command, and the in-context examples."""

from __future__ import annotations

import json
import random
from pathlib import Path

import pytest

from nsplan.cli.main import main
from nsplan.domains import get_domain
from nsplan.errors import ConfigError
from nsplan.model import Plan, validate
from nsplan.pddl import load_task, parse_task
from nsplan.pipeline import (
    build_example,
    make_method,
    planning_examples,
    subgoals_from_plan,
)
from nsplan.pipeline.examples import load_example
from pipeline_support import generated

IPC = Path(__file__).parent.parent / "data" / "ipc"
BW = IPC / "blocksworld"


@pytest.mark.parametrize(
    "spec,needle",
    [
        ("nope", "known: fd, symbolic"),
        ("symbolic:colour=red", "valid: alias"),
        ("symbolic:decomposer=magic", "decomposer must be one of"),
        ("symbolic:max_depth=two", "not a valid int"),
        ("symbolic:decomposer", "not key=value"),
        ("cot", "needs a language model"),
        ("symbolic", "needs a language model"),
    ],
)
def test_bad_method_specs_are_config_errors(spec: str, needle: str) -> None:
    """Unknown names, parameters and values raise ConfigError saying what is valid."""
    with pytest.raises(ConfigError, match=needle):
        make_method(spec)


def test_method_names_and_fd_default_alias() -> None:
    """Each method reports its own name; fd defaults to seq-opt-fdss-1 as in the paper."""
    fd = make_method("fd")
    assert fd.name == "fd" and "fd" in fd.subgoal_planner.name  # type: ignore[attr-defined]
    assert fd.subgoal_planner.config.name == "seq-opt-fdss-1"  # type: ignore[attr-defined]
    assert make_method("symbolic:decomposer=agenda").name == "symbolic"


def test_cli_plan_writes_plan_and_trace(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Exit 0 with a validated plan file and a trace naming every stage."""
    plan_file, trace_file = tmp_path / "p.plan", tmp_path / "t.json"
    code = main(
        [
            "plan",
            str(BW / "domain.pddl"),
            str(BW / "probBLOCKS-4-0.pddl"),
            "--method",
            "symbolic",
            "--decomposer",
            "agenda",
            "-o",
            str(plan_file),
            "--trace",
            str(trace_file),
        ]
    )
    assert code == 0
    task = load_task(BW / "domain.pddl", BW / "probBLOCKS-4-0.pddl")
    from nsplan.model import read_plan

    assert validate(task, read_plan(plan_file)).valid
    trace = json.loads(trace_file.read_text())
    assert trace["schema"] == "nsplan.pipeline.trace/1"
    assert {"decompositions", "subgoals", "validation", "verdict"} <= set(trace)
    assert "valid plan" in capsys.readouterr().out


def test_cli_exit_codes_for_bad_input_and_no_plan(tmp_path: Path) -> None:
    """2 for a missing file or a flag the method does not take, 1 when no plan is found."""
    assert (
        main(["plan", str(BW / "domain.pddl"), str(tmp_path / "missing.pddl"), "--method", "fd"])
        == 2
    )
    assert (
        main(
            [
                "plan",
                str(BW / "domain.pddl"),
                str(BW / "probBLOCKS-4-0.pddl"),
                "--method",
                "fd",
                "--ns",
                "3",
            ]
        )
        == 2
    )
    bad = tmp_path / "bad.pddl"
    bad.write_text(
        "(define (problem x) (:domain BLOCKS) (:objects a b - block) "
        "(:init (clear a) (clear b) (ontable a) (ontable b) (handempty)) "
        "(:goal (and (holding a) (handempty))))"
    )
    trace = tmp_path / "t.json"
    code = main(
        [
            "plan",
            str(BW / "domain.pddl"),
            str(bad),
            "--method",
            "symbolic",
            "--decomposer",
            "agenda",
            "--trace",
            str(trace),
            "--time-limit",
            "20",
        ]
    )
    assert code == 1
    verdict = json.loads(trace.read_text())["verdict"]
    assert verdict["success"] is False and verdict["failure_stage"] == "planning"


@pytest.mark.parametrize("domain", ["blocksworld-new", "gripper-new", "barman-new"])
def test_shipped_examples_are_true(domain: str) -> None:
    """Each shipped example's plan validates and its subgoals are those its plan reaches."""
    ex = load_example(domain)
    assert ex is not None
    task = parse_task(get_domain(domain).domain_pddl, ex.problem_pddl)
    plan = Plan.of(ex.plan)
    assert validate(task, plan).valid
    got = subgoals_from_plan(task, plan)
    assert [[str(x) for x in sg] for sg in got] == [list(sg) for sg in ex.subgoals]
    assert ex.explanation.count("To reach") == len(ex.subgoals)


def test_examples_are_built_for_a_domain_without_any() -> None:
    """An IPC domain with no shipped example gets one from a seeded random walk, valid."""
    task = load_task(IPC / "gripper" / "domain.pddl", IPC / "gripper" / "prob01.pddl")
    ex = build_example(task, random.Random(3))
    solved = parse_task(task.domain_pddl, ex.problem_pddl)
    assert validate(solved, Plan.of(ex.plan)).valid
    assert ex == build_example(task, random.Random(3)), "same seed, same example"


def test_planning_examples_are_valid_subproblems() -> None:
    """planning_examples cuts a solved example into (state, subgoal, plan) triples that hold."""
    task = generated("blocksworld-new", 5)
    examples = planning_examples(task, 3)
    assert examples
    ex_task = parse_task(task.domain_pddl, load_example("blocksworld-new").problem_pddl)  # type: ignore[union-attr]
    for ex in examples:
        sub = ex_task.with_problem(init=ex.state, goal=ex.goal)
        assert validate(sub, ex.plan).valid


@pytest.mark.parametrize("name", ["nsplan.pipeline", "nsplan.grammars"])
def test_pipeline_public_names_exist(name: str) -> None:
    """Every name the pipeline packages export exists and is public."""
    import importlib

    module = importlib.import_module(name)
    assert len(module.__all__) == len(set(module.__all__))
    for item in module.__all__:
        assert hasattr(module, item) and not item.startswith("_")


def test_trace_and_records_do_not_depend_on_hash_seed() -> None:
    """The agenda's order and the plan are the same under two PYTHONHASHSEEDs."""
    import os
    import subprocess
    import sys

    code = (
        "import json;from nsplan.pddl import load_task;from nsplan.pipeline import make_method;"
        "from nsplan.planners import Budget;"
        f"t=load_task({str(BW / 'domain.pddl')!r},{str(BW / 'probBLOCKS-5-0.pddl')!r});"
        "r=make_method('symbolic:decomposer=agenda').solve(t,Budget(30));"
        "print([str(s) for s in r.plan], r.details['trace']['decompositions'][0]['order'])"
    )
    outs = []
    for seed in ("1", "2"):
        env = dict(os.environ, PYTHONHASHSEED=seed)
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
        assert done.returncode == 0, done.stderr
        outs.append(done.stdout)
    assert outs[0] == outs[1]


def test_cli_formulation_flags_are_checked_before_any_model_call(tmp_path: Path) -> None:
    """A scene without a goal, an unreadable record, or PROBLEM and --scene together: exit 2."""
    scene = tmp_path / "scene.txt"
    scene.write_text("three blocks on a table")
    broken = tmp_path / "p.json"
    broken.write_text("{not json")
    domain = str(BW / "domain.pddl")
    assert main(["plan", domain, "--scene", str(scene), "--method", "fd"]) == 2
    assert main(["plan", domain, "--from-json", str(broken), "--method", "fd"]) == 2
    assert main(["plan", domain, str(BW / "probBLOCKS-4-0.pddl"), "--goal", "x"]) == 2
    assert main(["plan", domain, "--method", "fd"]) == 2


@pytest.mark.parametrize("spec", ["mcts", "mcts-nodecomp:ns=3", "cot"])
def test_model_methods_build_or_name_the_missing_module(spec: str) -> None:
    """With a model, mcts/cot build a planner, or raise ConfigError naming the missing module."""
    from pipeline_support import ScriptedModel

    try:
        planner = make_method(spec, model=ScriptedModel(["1. (clear b1)"]))
    except ConfigError as exc:
        assert "nsplan.mcts" in str(exc) or "nsplan.pipeline.cot" in str(exc)
    else:
        assert planner.name == spec.split(":")[0]
