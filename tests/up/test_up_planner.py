"""nsplan as unified-planning's ``OneshotPlanner(name="nsplan")``, through UP's own API.

Every plan nsplan returns is checked by UP's own ``SequentialPlanValidator``, so the way back
(nsplan's step names to UP's actions and objects) is proven right, not only nsplan's plan.
"""

from __future__ import annotations

import pytest
from unified_planning.engines import PlanGenerationResultStatus as UPStatus
from unified_planning.engines import SequentialPlanValidator
from unified_planning.io import PDDLReader
from unified_planning.shortcuts import (
    BoolType,
    InstantaneousAction,
    Not,
    Object,
    OneshotPlanner,
    Problem,
    UserType,
)

import nsplan.up
from nsplan.domains import get_domain
from nsplan.errors import ConfigError, LLMConfigError
from nsplan.pipeline import make_method
from nsplan.planners.base import Budget, Status
from support import DATA

SOLVED = (UPStatus.SOLVED_SATISFICING, UPStatus.SOLVED_OPTIMALLY)


def generated(domain: str, n: int, index: int = 0) -> object:
    """Return a generated benchmark problem read by UP's PDDL reader."""
    dom = get_domain(domain)
    problem = dom.generate(n=n, seed=0, index=index)
    return PDDLReader().parse_problem_string(dom.domain_pddl, problem.problem_pddl)


def assert_valid_by_up(problem: object, result: object) -> None:
    """Check that ``result`` is solved and that UP's own validator accepts its plan."""
    assert result.status in SOLVED, result.log_messages  # type: ignore[attr-defined]
    verdict = SequentialPlanValidator().validate(problem, result.plan)  # type: ignore[attr-defined]
    assert verdict.status.name == "VALID", verdict.log_messages


@pytest.mark.parametrize(
    ("domain", "n"), [("blocksworld-new", 4), ("gripper-new", 3), ("barman-new", 2)]
)
@pytest.mark.parametrize("params", [{}, {"method": "fd:alias=lama-first"}], ids=["default", "fd"])
def test_benchmark_domains_are_solved_and_plans_map_back(
    domain: str, n: int, params: dict[str, str]
) -> None:
    """The default method (agenda) and Fast Downward solve each paper domain via UP."""
    problem = generated(domain, n)
    with OneshotPlanner(name="nsplan", params=params) as planner:
        result = planner.solve(problem, timeout=60)
    assert_valid_by_up(problem, result)
    assert result.engine_name.startswith("nsplan (")
    assert result.metrics["nsplan_plan_length"] == str(len(result.plan.actions))


@pytest.mark.parametrize(
    ("folder", "name"), [("blocksworld", "probBLOCKS-4-0"), ("gripper", "prob01")]
)
def test_ipc_instances_are_solved(folder: str, name: str) -> None:
    """Real IPC files (upper-case names in BLOCKS-4-0) read by UP come back as UP plans."""
    base = DATA / "ipc" / folder
    problem = PDDLReader().parse_problem(str(base / "domain.pddl"), str(base / f"{name}.pddl"))
    with OneshotPlanner(name="nsplan") as planner:
        result = planner.solve(problem, timeout=60)
    assert_valid_by_up(problem, result)


def test_optimal_fd_says_solved_optimally() -> None:
    """``fd``'s default (seq-opt-fdss-1) is optimal: UP hears SOLVED_OPTIMALLY, not less."""
    problem = generated("blocksworld-new", 3)
    with OneshotPlanner(name="nsplan", params={"method": "fd"}) as planner:
        result = planner.solve(problem, timeout=60)
    assert result.status is UPStatus.SOLVED_OPTIMALLY
    assert_valid_by_up(problem, result)


def _renamed_problem() -> Problem:
    """Build a problem whose names PDDL cannot keep: case clashes, spaces, a keyword."""
    thing = UserType("Thing Type")
    on = UserType("object")  # a user type called "object" is renamed by UP's writer
    lit = _fluent("Lit", thing)
    done = _fluent("and", on)
    switch = InstantaneousAction("Switch On", t=thing)
    switch.add_precondition(Not(lit(switch.t)))
    switch.add_effect(lit(switch.t), True)
    finish = InstantaneousAction("finish", t=thing, o=on)
    finish.add_precondition(lit(finish.t))
    finish.add_effect(done(finish.o), True)
    problem = Problem("Renamed Problem")
    problem.add_fluent(lit, default_initial_value=False)
    problem.add_fluent(done, default_initial_value=False)
    problem.add_actions([switch, finish])
    big, small, target = Object("A", thing), Object("a", thing), Object("1st", on)
    problem.add_objects([big, small, target])
    problem.add_goal(lit(big))
    problem.add_goal(done(target))
    return problem


def _fluent(name: str, typ: object) -> object:
    from unified_planning.shortcuts import Fluent

    return Fluent(name, BoolType(), x=typ)


def test_renamed_objects_and_actions_map_back_to_the_originals() -> None:
    """Objects ``A`` and ``a``, action ``Switch On``: the plan names UP's own items."""
    problem = _renamed_problem()
    with OneshotPlanner(name="nsplan") as planner:
        result = planner.solve(problem, timeout=30)
    assert_valid_by_up(problem, result)
    objects = {p.object().name for step in result.plan.actions for p in step.actual_parameters}
    assert "A" in objects and "1st" in objects
    assert {step.action.name for step in result.plan.actions} == {"Switch On", "finish"}


def test_unsolvable_gives_nsplan_status_in_up_terms() -> None:
    """A goal no action reaches: Fast Downward proves it from the initial state, so nsplan
    says unsolvable-proven and UP hears UNSOLVABLE_PROVEN, the reason in the log."""
    problem = _renamed_problem()
    lit, big = problem.fluent("Lit"), problem.object("A")
    problem.set_initial_value(lit(big), True)
    problem.add_goal(Not(lit(big)))  # no action makes a lit thing unlit
    method = "fd:alias=lama-first"
    with OneshotPlanner(name="nsplan", params={"method": method}) as planner:
        result = planner.solve(problem, timeout=30)
    direct = make_method(method).solve(nsplan.up.translate(problem).task, Budget(time_s=30))
    assert direct.status is Status.UNSOLVABLE
    assert result.status is UPStatus.UNSOLVABLE_PROVEN and result.plan is None
    (message,) = result.log_messages
    assert message.level.name == "ERROR" and "proved the task unsolvable" in message.message


def test_time_limit_maps_to_timeout() -> None:
    """Optimal Fast Downward (LM-cut) cannot solve Barman-new with 3 cocktails in 20 s: 1 s
    is a timeout, far from the edge, and nsplan stops the planner when the second is up."""
    problem = generated("barman-new", 3)
    with OneshotPlanner(name="nsplan", params={"method": "fd:alias=seq-opt-lmcut"}) as planner:
        result = planner.solve(problem, timeout=1)
    assert result.status is UPStatus.TIMEOUT and result.plan is None
    assert "wall-clock limit reached" in result.log_messages[0].message
    assert float(result.metrics["engine_internal_time"]) < 10


@pytest.mark.parametrize(
    ("params", "error", "text"),
    [
        ({"method": "nope"}, ConfigError, "unknown method 'nope'"),
        ({"method": "symbolic:decomposer=magic"}, ConfigError, "decomposer"),
        ({"method": "fd", "sed": 1}, ConfigError, "unknown parameter sed"),
        ({"seed": "1"}, ConfigError, "seed must be an integer"),
        ({"memory_mb": -5}, ConfigError, "memory limit"),
        ({"llm": "no-such-backend"}, LLMConfigError, "no-such-backend"),
        ({"method": "symbolic", "llm": "gguf:/no/such.gguf"}, LLMConfigError, "not found"),
    ],
)
def test_bad_parameters_are_refused_when_the_engine_is_built(
    params: dict[str, object], error: type[Exception], text: str
) -> None:
    """A wrong method, parameter or model spec fails at ``OneshotPlanner(...)``, typed."""
    with pytest.raises(error, match=text):
        OneshotPlanner(name="nsplan", params=params)


def test_infinite_timeout_is_no_limit() -> None:
    """``timeout=math.inf`` is "no limit", as for nsplan's budgets, not an error."""
    import math

    problem = generated("blocksworld-new", 3)
    with OneshotPlanner(name="nsplan") as planner:
        assert_valid_by_up(problem, planner.solve(problem, timeout=math.inf))


def test_a_method_without_a_model_never_builds_one() -> None:
    """``fd`` with ``llm`` given still runs without a model (the spec is only checked)."""
    problem = generated("gripper-new", 2)
    with OneshotPlanner(name="nsplan", params={"method": "fd", "llm": "embedded"}) as planner:
        result = planner.solve(problem, timeout=60)
        assert planner._model is None  # noqa: SLF001 - the one observable of "not built"
    assert_valid_by_up(problem, result)


def test_same_seed_same_plan() -> None:
    """Each solve builds the method afresh with the engine's seed: two solves agree."""
    problem = generated("blocksworld-new", 5, index=1)
    with OneshotPlanner(name="nsplan", params={"seed": 3}) as planner:
        first = planner.solve(problem, timeout=60)
        second = planner.solve(problem, timeout=60)
    assert str(first.plan) == str(second.plan)


def test_ignored_arguments_are_warned_about() -> None:
    """A heuristic nsplan cannot use is named in a warning, as UP asks of engines."""
    problem = generated("blocksworld-new", 2)
    with OneshotPlanner(name="nsplan") as planner:
        with pytest.warns(UserWarning, match="nsplan ignores heuristic"):
            result = planner.solve(problem, heuristic=lambda state: 0.0, timeout=30)
    assert_valid_by_up(problem, result)


def test_engine_classes_are_the_registered_ones() -> None:
    """``import nsplan.up`` registered both engines in UP's default environment."""
    from unified_planning.shortcuts import get_environment

    factory = get_environment().factory
    assert factory.engine("nsplan") is nsplan.up.NsplanPlanner
    assert factory.engine("nsplan-validator") is nsplan.up.NsplanValidator


@pytest.mark.slow
@pytest.mark.embedded
def test_model_method_asks_the_embedded_model_and_closes_it() -> None:
    """``symbolic`` (the model decomposes) with the embedded SmolLM2: the model is asked,
    the run ends in a plan UP accepts or a named failure, and ``with`` closes the model."""
    problem = generated("blocksworld-new", 2)
    params = {"method": "symbolic", "llm": "embedded"}
    with OneshotPlanner(name="nsplan", params=params) as planner:
        result = planner.solve(problem, timeout=30)
        assert planner._model is not None  # noqa: SLF001 - built for a model method
    assert planner._model is None  # noqa: SLF001 - closed and dropped by destroy()
    assert int(result.metrics["nsplan_model_calls"]) >= 1
    if result.plan is not None:
        assert_valid_by_up(problem, result)
    else:
        assert result.log_messages[0].level.name == "ERROR"


_SAME_BYTES = """
import nsplan.up
from unified_planning.io import PDDLReader
from unified_planning.shortcuts import OneshotPlanner, get_environment
get_environment().credits_stream = None
problem = PDDLReader().parse_problem({domain!r}, {problem!r})
writer = nsplan.up.translate(problem).writer
print(writer.get_domain(), writer.get_problem())
with OneshotPlanner(name="nsplan", params={{"method": "fd:alias=lama-first"}}) as planner:
    print(planner.solve(problem, timeout=60).plan)
"""


@pytest.mark.slow
def test_same_text_and_plan_under_every_hash_seed() -> None:
    """Caldera's constants (UP keeps them in sets) are written, named and planned with in
    one order: two ``PYTHONHASHSEED``s give the same PDDL and the same plan."""
    import os
    import subprocess
    import sys

    base = DATA / "corpus-sample" / "caldera-opt18"
    code = _SAME_BYTES.format(domain=str(base / "domain.pddl"), problem=str(base / "p01.pddl"))
    outputs = []
    for seed in ("1", "2"):
        done = subprocess.run(
            [sys.executable, "-c", code],
            env={**os.environ, "PYTHONHASHSEED": seed},
            capture_output=True,
            text=True,
            timeout=120,
            check=True,
        )
        outputs.append(done.stdout)
    assert "(:constants" in outputs[0] and "SequentialPlan" in outputs[0]
    assert outputs[0] == outputs[1]
