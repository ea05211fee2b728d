"""Translate once, search per subgoal: the kept-translation path against translating each call.

Sub-problems are taken as the subgoal planner makes them: a state reached by applying a
prefix of a valid plan, and a goal of a few literals, one of them outside the final goal.
Both paths run the real Fast Downward; the temp-dir root of every test must end up empty.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

import pytest

from external.process_support import children_of, cmdline, group_members, wait_for
from nsplan.domains import get_domain
from nsplan.model import Literal, Task, validate
from nsplan.pddl import parse_task
from nsplan.planners import (
    Budget,
    FastDownward,
    FastDownwardReuse,
    GreedyBestFirstSearch,
    PlanResult,
    Status,
    solve_subproblem,
)
from nsplan.planners.fd_reuse import TRANSLATE_OPTIONS
from nsplan.planners.fd_sas import SASEncodingError, SASTask
from planners.planner_support import SMALL, blocks_task, shared_task

#: (domain, n): small generated problems of the three paper domains.
DOMAINS = [("blocksworld-new", 4), ("gripper-new", 3), ("barman-new", 2)]


def _task(domain: str, n: int, seed: int = 1) -> Task:
    d = get_domain(domain)
    return parse_task(d.domain_pddl, d.generate(n, seed).problem_pddl)


def _subproblems(
    task: Task, count: int = 3, literals: int = 2
) -> list[tuple[frozenset, tuple[Literal, ...]]]:
    """States after prefixes of a valid plan, each with ``literals`` goal literals and one
    more, outside the goal."""
    plan = GreedyBestFirstSearch().solve(task, Budget(30)).plan
    assert plan is not None and len(plan) >= 3
    states = [task.init]
    for step in plan:
        states.append(task.ground(step.name, step.args).apply(states[-1]))
    goal_atoms = {lit.atom for lit in task.goal}
    out = []
    for k in range(count):
        i = k * len(plan) // count
        # The extra literal holds at the plan's end, with the goal: the conjunction is solvable.
        state, final = states[i], states[-1]
        extra = sorted(a for a in final - state if a not in goal_atoms)
        extra = extra or sorted(a for a in final if a not in goal_atoms)
        goal = [task.goal[(k + j) % len(task.goal)] for j in range(min(literals, len(task.goal)))]
        out.append((state, (*dict.fromkeys(goal), *(Literal(a) for a in extra[:1]))))
    return out


def _planners(fd_driver: Path, root: Path, alias: str) -> tuple[FastDownward, FastDownwardReuse]:
    each = FastDownward(alias=alias, driver=fd_driver, workdir_root=root)
    return each, FastDownwardReuse(alias=alias, driver=fd_driver, workdir_root=root)


def _check(task: Task, state: frozenset, goal: tuple[Literal, ...], result: PlanResult) -> None:
    if result.plan is not None:
        report = validate(task.with_problem(init=state, goal=goal), result.plan)
        assert report.valid, report.describe()


@pytest.mark.parametrize("alias", ["lama-first", "seq-opt-lmcut"])
@pytest.mark.parametrize(("domain", "n"), DOMAINS, ids=[d for d, _ in DOMAINS])
def test_kept_translation_agrees_with_translating_each_call(
    fd_driver: Path, workdir_root: Path, domain: str, n: int, alias: str
) -> None:
    """Same verdicts, valid plans, equal optimal lengths; later calls search the kept task."""
    task = _task(domain, n)
    each, once = _planners(fd_driver, workdir_root, alias)
    translations = []
    # An optimal search gets one goal literal (and the extra one): small enough to be quick.
    for state, goal in _subproblems(task, literals=1 if each.config.optimal else 2):
        a = solve_subproblem(each, task, state, goal, Budget(60))
        b = solve_subproblem(once, task, state, goal, Budget(60))
        assert a.status is b.status, (a.message, b.message)
        assert b.solved
        _check(task, state, goal, a)
        _check(task, state, goal, b)
        if alias == "seq-opt-lmcut":
            assert a.plan is not None and b.plan is not None
            assert len(a.plan) == len(b.plan)
        translations.append(b.details["translate"]["translation"])
    assert translations == ["fresh", "kept", "kept"]


@pytest.mark.slow
@pytest.mark.parametrize(("folder", "problem"), SMALL, ids=[f for f, _ in SMALL])
def test_kept_translation_agrees_on_the_shared_fixtures(
    fd_driver: Path, workdir_root: Path, folder: str, problem: str
) -> None:
    """Derived predicates (lights), conditional effects (briefcase), typed logistics..."""
    task = shared_task(folder, problem)
    each, once = _planners(fd_driver, workdir_root, "lama-first")
    translations = []
    for state, goal in _subproblems(task):
        a = solve_subproblem(each, task, state, goal, Budget(60))
        b = solve_subproblem(once, task, state, goal, Budget(60))
        assert a.status is b.status, (a.message, b.message)
        _check(task, state, goal, b)
        translations.append(b.details["translate"]["translation"])
    assert translations == ["fresh", "kept", "kept"]


def test_unsolvable_subgoal_has_the_same_status_both_ways(
    fd_driver: Path, workdir_root: Path
) -> None:
    """Two blocks on each other: each way proves it unsolvable, the kept task searched."""
    task = _task("blocksworld-new", 3)
    each, once = _planners(fd_driver, workdir_root, "lama-first")
    state, goal = _subproblems(task, 1)[0]
    solve_subproblem(once, task, state, goal, Budget(60))  # translates and keeps
    b1, b2 = sorted(o for o in task.objects if task.objects[o] == "block")[:2]
    cycle = (Literal(("on", (b1, b2))), Literal(("on", (b2, b1))))
    a = solve_subproblem(each, task, state, cycle, Budget(60))
    b = solve_subproblem(once, task, state, cycle, Budget(60))
    assert a.status is b.status is Status.UNSOLVABLE, (a.message, b.message)
    assert b.details["translate"]["translation"] == "kept"


def test_a_state_the_translation_cannot_express_is_planned_by_translating(
    fd_driver: Path, workdir_root: Path
) -> None:
    """A ball both in a room and in a gripper: an atom with no SAS fact; fall back."""
    task = _task("gripper-new", 3)
    each, once = _planners(fd_driver, workdir_root, "lama-first")
    state, goal = _subproblems(task, 1)[0]
    solve_subproblem(once, task, state, goal, Budget(60))
    ball = next(a for a in sorted(state) if a[0] == "at" and a[1][0].startswith("ball"))
    gripper = next(a for a in sorted(state) if a[0] == "free")
    odd = state - {gripper} | {("carry", (ball[1][0], gripper[1][0]))}
    a = solve_subproblem(each, task, odd, goal, Budget(60))
    b = solve_subproblem(once, task, odd, goal, Budget(60))
    assert a.status is b.status
    _check(task, odd, goal, b)
    translate = b.details["translate"]
    assert translate["translation"] == "fallback"
    assert translate["why"].startswith("state atom (carry "), translate


def test_a_negated_multi_valued_goal_falls_back(fd_driver: Path, workdir_root: Path) -> None:
    """(not (at ball room)) is a disjunction of the ball's other places: planned afresh."""
    task = _task("gripper-new", 3)
    _, once = _planners(fd_driver, workdir_root, "lama-first")
    state, goal = _subproblems(task, 1)[0]
    solve_subproblem(once, task, state, goal, Budget(60))
    ball = next(a for a in sorted(state) if a[0] == "at" and a[1][0].startswith("ball"))
    result = solve_subproblem(once, task, state, (Literal(ball, positive=False),), Budget(60))
    assert result.solved
    assert "disjunction" in result.details["translate"]["why"]
    _check(task, state, (Literal(ball, positive=False),), result)


def test_the_translation_reads_back_byte_for_byte(fd_driver: Path, workdir_root: Path) -> None:
    """Writing a translation's own init and goal into it gives the translator's file."""
    task = _task("barman-new", 2)
    fd = FastDownward(driver=fd_driver, workdir_root=workdir_root)
    with fd.workspace() as ws:
        ws.write("domain.pddl", task.domain_pddl)
        ws.write("problem.pddl", task.problem_pddl())
        assert fd.translate_in(ws, Budget(60), TRANSLATE_OPTIONS).returncode == 0
        text = (ws.path / "output.sas").read_text(encoding="utf-8")
    sas = SASTask.read(text)
    assert sas.encode(task.init, task.goal, sas.constants(task.init)) == text
    with pytest.raises(SASEncodingError, match="no fact"):
        sas.encode(task.init | {("contains", ("shot1", "nonsense"))}, task.goal, frozenset())


def test_timeouts_are_timeouts_and_leave_nothing(fd_driver: Path, workdir_root: Path) -> None:
    """Out of time in the translation (nothing kept) and in a kept task's search."""
    task = blocks_task("blocks-14-hard.pddl")
    once = FastDownwardReuse(search="astar(blind())", driver=fd_driver, workdir_root=workdir_root)
    first = once.solve(task, Budget(0.01))
    assert first.status is Status.TIMEOUT, first.message
    clear = next(a for a in sorted(task.init) if a[0] == "clear")
    easy = (Literal(("holding", clear[1])),)  # one pick-up or unstack away
    primed = solve_subproblem(once, task, task.init, easy, Budget(60))
    assert primed.solved and primed.details["translate"]["translation"] == "fresh"
    start = time.monotonic()
    hard = once.solve(task, Budget(1.0))
    assert hard.status is Status.TIMEOUT, hard.message
    assert hard.details["translate"]["translation"] == "kept"
    assert time.monotonic() - start < 1.0 + 2.5


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="reads /proc")
def test_a_killed_search_is_an_error_and_leaves_nothing(
    fd_driver: Path, workdir_root: Path
) -> None:
    """SIGKILL to a kept task's search: an error naming the signal, no temp dir left."""
    task = blocks_task("blocks-14-hard.pddl")
    each = FastDownward(search="astar(blind())", driver=fd_driver, workdir_root=workdir_root)
    once = FastDownwardReuse(search="astar(blind())", driver=fd_driver, workdir_root=workdir_root)
    results: dict[str, PlanResult] = {}
    for name, planner in (("each", each), ("once", once)):
        if name == "once":
            goal = (task.goal[0],)
            solve_subproblem(once, task, task.init, goal, Budget(60))  # keep the translation
        killer = threading.Thread(target=_kill_search, daemon=True)
        killer.start()
        results[name] = planner.solve(task, Budget(60))
        killer.join(10)
        assert list(workdir_root.iterdir()) == []
    assert results["each"].status is results["once"].status is Status.ERROR
    assert results["each"].message == results["once"].message
    assert results["once"].details["translate"]["translation"] == "kept"


def _kill_search() -> None:
    """Wait for this process's Fast Downward search and SIGKILL its whole group."""
    found: list[int] = []

    def search_running() -> bool:
        for driver in children_of(os.getpid()):
            if "fast-downward" in cmdline(driver):
                members = group_members(driver)
                if any("bin/downward" in cmdline(p) for p in members):
                    found.append(driver)
                    return True
        return False

    if wait_for(search_running, timeout_s=30):
        os.killpg(found[0], signal.SIGKILL)


def test_the_cache_is_bounded(fd_driver: Path, workdir_root: Path) -> None:
    """With room for one translation, a second problem pushes the first one out."""
    one, two = _task("gripper-new", 2, seed=1), _task("gripper-new", 3, seed=2)
    once = FastDownwardReuse(driver=fd_driver, workdir_root=workdir_root, cache_size=1)
    seen = [once.solve(t, Budget(60)).details["translate"]["translation"] for t in (one, two, one)]
    assert seen == ["fresh", "fresh", "fresh"]


def test_a_portfolio_alias_runs_on_the_kept_task(fd_driver: Path, workdir_root: Path) -> None:
    """seq-opt-fdss-1 takes a .sas input too: optimal plans as long as lmcut's."""
    task = _task("blocksworld-new", 3)
    lmcut = FastDownward(alias="seq-opt-lmcut", driver=fd_driver, workdir_root=workdir_root)
    fdss = FastDownwardReuse(alias="seq-opt-fdss-1", driver=fd_driver, workdir_root=workdir_root)
    for state, goal in _subproblems(task, count=2, literals=1):
        a = solve_subproblem(lmcut, task, state, goal, Budget(60))
        b = solve_subproblem(fdss, task, state, goal, Budget(20))
        assert b.status is Status.SOLVED_OPTIMAL, b.message
        assert a.plan is not None and b.plan is not None and len(a.plan) == len(b.plan)
        _check(task, state, goal, b)
    assert b.details["translate"]["translation"] == "kept"


def test_symbolic_methods_translate_once_and_the_paper_each_call() -> None:
    """translate=once is nsplan's default for planner=fd; PAPER_SYMBOLIC translates each."""
    from nsplan.pipeline.methods import PAPER_SYMBOLIC, make_method

    task = _task("gripper-new", 2)
    seen = {}
    for spec in ("symbolic:decomposer=agenda,planner=fd", PAPER_SYMBOLIC + ",decomposer=agenda"):
        result = make_method(spec).solve(task, Budget(60))
        assert result.solved
        planned = [r for r in result.details["trace"]["subgoals"] if r.get("action") == "planned"]
        seen[spec] = {r.get("details", {}).get("translate", {}).get("mode") for r in planned}
    assert list(seen.values()) == [{"once"}, {None}]
