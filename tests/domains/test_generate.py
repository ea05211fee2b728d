"""Generated problems: reproducible bytes, stable names, object counts, well-formed PDDL."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from pddl.parser.problem import ProblemParser

from domains.sampling import sample_id, sweep_sample
from nsplan.domains import DOMAINS, BenchmarkDomain, GeneratedProblem, get_domain
from nsplan.errors import ConfigError


def _generate(pick: tuple[str, int, int]) -> GeneratedProblem:
    name, n, index = pick
    return get_domain(name).generate(n, 0, index)


def test_same_identity_gives_the_same_problem(domain: BenchmarkDomain) -> None:
    """The same (domain, n, seed, index) always gives an equal problem with equal texts."""
    n = domain.sweep_ns[-1]
    assert domain.generate(n, 5, 17) == domain.generate(n, 5, 17)


def test_problems_vary_with_seed_and_index(domain: BenchmarkDomain) -> None:
    """Different seeds or indices give different problems (the generator is really random)."""
    n = domain.sweep_ns[-1]
    texts = {
        domain.generate(n, s, i).problem_pddl.split("(:init")[1] for s in range(3) for i in range(5)
    }
    assert len(texts) >= 12


def test_bytes_do_not_depend_on_the_interpreter_run() -> None:
    """A fresh interpreter with another hash seed writes byte-identical problems."""
    code = (
        "import hashlib;from nsplan.domains import DOMAINS\n"
        "h=hashlib.sha256()\n"
        "for d in DOMAINS.values():\n"
        "    for n in d.sweep_ns:\n"
        "        p=d.generate(n,3,n)\n"
        "        h.update((p.problem_pddl+p.scene_text+p.goal_text).encode())\n"
        "print(h.hexdigest())"
    )
    digests = set()
    for hash_seed in ("0", "12345"):
        env = dict(os.environ, PYTHONHASHSEED=hash_seed)
        run = subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
        )
        digests.add(run.stdout.strip())
    assert len(digests) == 1


def test_names_are_stable() -> None:
    """Problem names spell out domain, n, seed and index."""
    p = get_domain("blocksworld-new").generate(5, 0, 3)
    assert p.name == "blocksworld-new-n05-s0-i003"
    assert p.problem_pddl.startswith("(define (problem blocksworld-new-n05-s0-i003)\n")
    assert get_domain("barman-new").generate(10, 42, 29).name == "barman-new-n10-s42-i029"


def test_index_does_not_depend_on_earlier_problems() -> None:
    """Problem i is the same whether or not problems 0..i-1 were generated first."""
    d = get_domain("gripper-new")
    alone = d.generate(6, 1, 9)
    for i in range(9):
        d.generate(6, 1, i)
    assert d.generate(6, 1, 9) == alone


@pytest.mark.parametrize("n", range(3, 11))
def test_blocksworld_new_counts(n: int) -> None:
    """n blocks, six interim positions p1..p6 and one to three stack positions t1..tk."""
    for index in range(10):
        p = get_domain("blocksworld-new").generate(n, 0, index)
        assert p.objects_of_type("block") == tuple(f"b{i}" for i in range(1, n + 1))
        positions = p.objects_of_type("position")
        interim = [x for x in positions if x.startswith("p")]
        stacks = [x for x in positions if x.startswith("t")]
        assert interim == [f"p{i}" for i in range(1, 7)]
        assert 1 <= len(stacks) <= 3


@pytest.mark.parametrize("n", range(2, 11))
def test_gripper_new_counts(n: int) -> None:
    """4 robots, 8 grippers (two per robot), 4 rooms and n balls."""
    p = get_domain("gripper-new").generate(n, 0, n)
    assert len(p.objects_of_type("robot")) == 4
    assert len(p.objects_of_type("gripper")) == 8
    assert len(p.objects_of_type("room")) == 4
    assert len(p.objects_of_type("ball")) == n
    owners = [args[0] for pred, args in p.init if pred == "has-gripper"]
    assert sorted(owners) == sorted(2 * list(p.objects_of_type("robot")))


@pytest.mark.parametrize("name", ["barman-new", "barman"])
@pytest.mark.parametrize("n", range(2, 11))
def test_barman_counts(name: str, n: int) -> None:
    """n cocktails, n + 1 shots, 3 ingredients, 2 hands, one shaker."""
    p = get_domain(name).generate(n, 0, n)
    assert len(p.objects_of_type("cocktail")) == n
    assert len(p.objects_of_type("shot")) == n + 1
    assert len(p.objects_of_type("ingredient")) == 3
    assert len(p.objects_of_type("hand")) == 2
    assert len(p.objects_of_type("shaker")) == 1


@pytest.mark.parametrize("pick", sweep_sample(["barman-new", "barman"]), ids=sample_id)
def test_barman_goal_serves_every_cocktail_in_a_different_shot(pick: tuple[str, int, int]) -> None:
    """Barman goals put each of the n cocktails into its own shot glass."""
    p = _generate(pick)
    shots = [args[0] for _, args in p.goal]
    cocktails = [args[1] for _, args in p.goal]
    assert len(set(shots)) == len(shots) == p.n
    assert sorted(cocktails) == sorted(p.objects_of_type("cocktail"))
    recipes = [args for pred, args in p.init if pred.startswith("cocktail-part")]
    assert len(recipes) == 2 * p.n


@pytest.mark.parametrize("pick", sweep_sample(["blocksworld-new"], per_n=3), ids=sample_id)
def test_blocksworld_new_goal_restacks_each_stack_in_place(pick: tuple[str, int, int]) -> None:
    """Every stack keeps its position and its blocks; stacks of two or more change order."""
    p = _generate(pick)
    start, target = _stacks(p.init), _stacks(p.goal)
    assert start.keys() == target.keys()
    assert any(len(s) >= 2 for s in start.values())
    for pos in start:
        assert sorted(start[pos]) == sorted(target[pos])
        if len(start[pos]) >= 2:
            assert start[pos] != target[pos]


def _stacks(atoms: tuple[tuple[str, tuple[str, ...]], ...]) -> dict[str, list[str]]:
    above = {args[1]: args[0] for pred, args in atoms if pred == "on"}
    out = {}
    for pred, args in atoms:
        if pred == "on-table":
            stack = [args[0]]
            while stack[-1] in above:
                stack.append(above[stack[-1]])
            out[args[1]] = stack
    return out


@pytest.mark.parametrize("pick", sweep_sample(["gripper-new"]), ids=sample_id)
def test_gripper_new_goal_fixes_every_robot_and_ball(pick: tuple[str, int, int]) -> None:
    """The goal says where each ball and each robot must end."""
    p = _generate(pick)
    assert sorted(a[0] for pred, a in p.goal if pred == "at") == sorted(p.objects_of_type("ball"))
    assert sorted(a[0] for pred, a in p.goal if pred == "at-robot") == sorted(
        p.objects_of_type("robot")
    )


def test_initial_state_never_satisfies_the_goal(
    sampled: tuple[BenchmarkDomain, GeneratedProblem],
) -> None:
    """No generated problem is trivially solved: some goal fact is false initially."""
    _, p = sampled
    assert not set(p.goal) <= set(p.init)


def test_problem_pddl_parses_and_matches_the_facts(
    sampled: tuple[BenchmarkDomain, GeneratedProblem],
) -> None:
    """The problem text parses with the pddl library and states exactly its facts."""
    _, p = sampled
    parsed = ProblemParser()(p.problem_pddl)
    assert parsed.name == p.name
    init = {(f.name, tuple(t.name for t in f.terms)) for f in parsed.init}
    assert init == set(p.init)
    assert len(p.init) == len(set(p.init)) and len(p.goal) == len(set(p.goal))
    assert {str(o) for o in parsed.objects} == {name for name, _ in p.objects}


@pytest.mark.parametrize(
    ("name", "n"),
    [("blocksworld-new", 25), ("gripper-new", 30), ("barman-new", 20), ("blocksworld", 30)],
)
def test_sizes_beyond_the_sweep_are_accepted(name: str, n: int) -> None:
    """The generators have no upper size limit."""
    p = get_domain(name).generate(n, 0, 0)
    assert p.n == n
    ProblemParser()(p.problem_pddl)


@pytest.mark.parametrize(("n", "seed", "index"), [(1, 0, 0), (5, -1, 0), (5, 0, -2)])
def test_bad_sizes_seeds_and_indices_are_config_errors(n: int, seed: int, index: int) -> None:
    """Sizes below the minimum and negative seeds or indices are rejected as bad input."""
    with pytest.raises(ConfigError):
        get_domain("blocksworld-new").generate(n, seed, index)


def test_every_domain_accepts_its_minimum_size() -> None:
    """The smallest accepted size still makes a problem with something to do."""
    for d in DOMAINS.values():
        p = d.generate(d.min_n, 0, 0)
        assert not set(p.goal) <= set(p.init)


@pytest.mark.parametrize("n", range(2, 11))
def test_barman_recipes_are_balanced(n: int) -> None:
    """Recipes use two different ingredients; the three possible pairs are used evenly."""
    for index in range(5):
        p = get_domain("barman-new").generate(n, 0, index)
        first = {a[0]: a[1] for pred, a in p.init if pred == "cocktail-part1"}
        second = {a[0]: a[1] for pred, a in p.init if pred == "cocktail-part2"}
        pairs = [frozenset((first[c], second[c])) for c in p.objects_of_type("cocktail")]
        assert all(len(pair) == 2 for pair in pairs)
        counts = [pairs.count(pair) for pair in set(pairs)]
        assert len(set(pairs)) == min(n, 3) and max(counts) - min(counts) <= 1
