"""make_method's registry, the ``nsplan plan`` command, and the in-context examples."""

from __future__ import annotations

import json
import random
import sys
from pathlib import Path

import pytest

from mcts import mcts_support
from nsplan.cli.main import main
from nsplan.decomposition import build_example, subgoals_from_plan
from nsplan.decomposition.agenda import AgendaDecomposer
from nsplan.decomposition.base import NoDecomposer
from nsplan.decomposition.examples import load_example
from nsplan.domains import get_domain
from nsplan.errors import ConfigError
from nsplan.mcts import planning_examples
from nsplan.model import Plan, Task, validate
from nsplan.pddl import load_task, parse_task
from nsplan.pipeline import make_method
from nsplan.pipeline.planner import NeuroSymbolicPlanner
from nsplan.planners import Budget, Planner
from pipeline_support import generated

DATA = Path(__file__).parent.parent / "data"
IPC = DATA / "ipc"
BW = IPC / "blocksworld"


@pytest.mark.parametrize(
    "spec,needle",
    [
        ("nope", "unknown method 'nope'; known: fd, symbolic"),
        ("symbolic:colour=red", r"unknown parameter\(s\) colour; valid: alias"),
        ("symbolic:decomposer=magic", "decomposer must be one of llm, agenda, landmarks, none"),
        ("symbolic:max_depth=two", "max[-_]depth='two' is not a valid int"),
        ("symbolic:decomposer", "'decomposer' is not key=value"),
        ("mcts:ns=three", "ns='three' is not a valid int"),
        ("mcts:nosuch=1", r"method mcts: unknown parameter\(s\) nosuch"),
        ("cot", "method cot needs a language model"),
        ("symbolic", "decomposer=llm needs a language model"),
    ],
)
def test_bad_method_specs_are_config_errors(spec: str, needle: str) -> None:
    """Unknown names, parameters and values raise ConfigError naming the bad part and
    (for names and parameters) what is valid."""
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


def test_an_example_is_built_where_the_first_walk_comes_back() -> None:
    """PlanBench's 4-block problems: the first seeded walk of 6 steps returned to its start,
    and the LLM decomposer failed with "the walk changed nothing" before it planned."""
    folder = DATA / "planbench" / "blocksworld"
    task = load_task(folder / "generated_domain.pddl", folder / "generated_basic/instance-2.pddl")
    ex = build_example(task, random.Random(0))
    assert validate(parse_task(task.domain_pddl, ex.problem_pddl), Plan.of(ex.plan)).valid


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


GOOD = "(unstack b2 b1)\n(put-down b2 p1)\n(pick-up b1 t1)"  # solves SUB
BAD = "(unstack b2 b1)\n(pick-up b1 t1)"  # the hand is full: pick-up is inapplicable


@pytest.fixture(scope="module")
def sub() -> Task:
    """The first three witness steps of blocksworld-new n=2 as a problem (GOOD solves it)."""
    task, plan = mcts_support.generated("blocksworld-new", 2)
    return mcts_support.segment(task, plan, 0, 3)[0]


@pytest.mark.parametrize(
    ("spec", "name", "decomposer"),
    [
        ("mcts:decomposer=agenda", "mcts", AgendaDecomposer),
        ("mcts-nodecomp:ns=3", "mcts-nodecomp", NoDecomposer),
        ("cot", "cot", None),
    ],
)
def test_model_methods_build_planners_named_after_the_method(
    spec: str, name: str, decomposer: type | None
) -> None:
    """With a model, mcts, mcts-nodecomp and cot build a Planner that reports the method's
    name; the MCTS methods plan each subgoal with the MCTS planner."""
    planner = make_method(spec, model=mcts_support.ScriptedModel([[GOOD]]))
    assert isinstance(planner, Planner)
    assert planner.name == name
    if decomposer is None:
        assert not isinstance(planner, NeuroSymbolicPlanner)
    else:
        assert isinstance(planner, NeuroSymbolicPlanner)
        assert type(planner.decomposer) is decomposer
        assert planner.subgoal_planner.name == "mcts"


@pytest.mark.parametrize("ns", [3, 4])
def test_mcts_ns_sets_the_samples_per_model_call(sub: Task, ns: int) -> None:
    """``ns=N`` asks the model for N plans in one call, and a sampled plan that reaches the
    goal is the method's plan."""
    model = mcts_support.ScriptedModel([[GOOD]])
    planner = make_method(f"mcts-nodecomp:ns={ns},fallback=none,resample_rounds=0", model=model)
    result = planner.solve(sub, Budget(30))
    assert [r.n for r in model.requests] == [ns]
    assert result.plan is not None and [str(s) for s in result.plan] == GOOD.split("\n")


@pytest.mark.parametrize("rounds", [0, 2])
def test_mcts_resample_rounds_sets_the_extra_rounds(sub: Task, rounds: int) -> None:
    """With samples that never reach the goal and no fallback, the method asks the model
    1 + resample_rounds times and ends without a plan."""
    model = mcts_support.ScriptedModel([[BAD]])
    spec = f"mcts-nodecomp:ns=2,fallback=none,resample_rounds={rounds}"
    result = make_method(spec, model=model).solve(sub, Budget(30))
    assert len(model.requests) == 1 + rounds
    assert not result.solved and result.plan is None


def test_mcts_fallback_symbolic_solves_what_the_samples_do_not(sub: Task) -> None:
    """``fallback=symbolic`` hands a sub-problem the samples cannot solve to the symbolic
    planner (a valid plan); ``fallback=none`` leaves it unsolved."""
    results = {}
    for fallback in ("symbolic", "none"):
        spec = f"mcts-nodecomp:ns=2,fallback={fallback},resample_rounds=0"
        model = mcts_support.ScriptedModel([[BAD]])
        results[fallback] = make_method(spec, model=model).solve(sub, Budget(30))
        assert len(model.requests) == 1
    assert results["symbolic"].solved and results["symbolic"].plan is not None
    assert validate(sub, results["symbolic"].plan).valid
    assert not results["none"].solved and results["none"].plan is None
