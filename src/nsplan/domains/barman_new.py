"""Barman-new: a two-handed barman robot prepares ``n`` cocktails, each in its own shot glass.

Every problem has one shaker, ``n + 1`` clean, empty shot glasses, three ingredients with a
dispenser each, and ``n`` cocktails whose recipes are two different ingredients, drawn at
random but balanced (three ingredients make only three pairs, so recipes repeat beyond
three cocktails). The goal puts each cocktail into a different shot glass, drawn at random;
exactly one shot glass is left over.

Solvable by construction: ``witness`` uses the left-over glass as a measuring glass. For each
cocktail it fills that glass at the two dispensers in turn, pouring each portion into the
shaker and cleaning the glass after each pour; then it shakes, pours the cocktail into the
target glass, empties and cleans the shaker. That is 14 steps per cocktail, so witness plans
are long, as the paper's barman plans are.
"""

from __future__ import annotations

import random

from nsplan.domains.base import BenchmarkDomain, GeneratedProblem, ProblemSpec
from nsplan.domains.render import Atom
from nsplan.domains.texts import counted, join_names, paragraph

NAME = "barman-new"
SHAKER = "shaker1"
HANDS = ("left", "right")
INGREDIENTS = ("ingredient1", "ingredient2", "ingredient3")
DISPENSERS = ("dispenser1", "dispenser2", "dispenser3")
LEVELS = ("l0", "l1", "l2")


def _recipes(n: int, rng: random.Random) -> list[tuple[str, str]]:
    """Draw ``n`` recipes that differ as much as three ingredients allow.

    Three ingredients make only three different pairs, so the pairs are dealt in shuffled
    rounds of three: up to three cocktails are always different drinks, and beyond that each
    pair is used equally often. Which ingredient is the first part is drawn per cocktail.
    """
    pairs = [(a, b) for i, a in enumerate(INGREDIENTS) for b in INGREDIENTS[i + 1 :]]
    recipes: list[tuple[str, str]] = []
    while len(recipes) < n:
        round_ = list(pairs)
        rng.shuffle(round_)
        recipes += [(a, b) if rng.random() < 0.5 else (b, a) for a, b in round_]
    return recipes[:n]


def build(n: int, rng: random.Random) -> ProblemSpec:
    """Draw the recipes and the target glass of each cocktail, and describe both."""
    shots = [f"shot{i}" for i in range(1, n + 2)]
    cocktails = [f"cocktail{i}" for i in range(1, n + 1)]
    recipes = _recipes(n, rng)
    targets = rng.sample(shots, n)  # targets[i] is the glass of cocktails[i]
    containers = [SHAKER, *shots]

    objects: tuple[tuple[str, str], ...] = ((SHAKER, "shaker"),)
    objects += tuple((h, "hand") for h in HANDS)
    objects += tuple((s, "shot") for s in shots)
    objects += tuple((i, "ingredient") for i in INGREDIENTS)
    objects += tuple((c, "cocktail") for c in cocktails)
    objects += tuple((d, "dispenser") for d in DISPENSERS)
    objects += tuple((lv, "level") for lv in LEVELS)
    init: list[Atom] = [("ontable", (c,)) for c in containers]
    init += [("dispenses", (d, i)) for d, i in zip(DISPENSERS, INGREDIENTS, strict=True)]
    init += [("clean", (c,)) for c in containers]
    init += [("empty", (c,)) for c in containers]
    init += [("handempty", (h,)) for h in HANDS]
    init += [("shaker-empty-level", (SHAKER, LEVELS[0])), ("shaker-level", (SHAKER, LEVELS[0]))]
    init += [("next", (a, b)) for a, b in zip(LEVELS, LEVELS[1:], strict=False)]
    for cocktail, (first, second) in zip(cocktails, recipes, strict=True):
        init += [("cocktail-part1", (cocktail, first)), ("cocktail-part2", (cocktail, second))]
    served = sorted(zip(targets, cocktails, strict=True), key=lambda p: int(p[0][4:]))
    goal: tuple[Atom, ...] = tuple(("contains", (shot, c)) for shot, c in served)
    return ProblemSpec(
        objects=objects,
        init=tuple(init),
        goal=goal,
        scene_text=_scene(shots, cocktails, recipes),
        goal_text=_goal(served),
    )


def _scene(shots: list[str], cocktails: list[str], recipes: list[tuple[str, str]]) -> str:
    dispensing = [f"{d} dispenses {i}" for d, i in zip(DISPENSERS, INGREDIENTS, strict=True)]
    menu = [
        f"{c} is made of {first} (first part) and {second} (second part)"
        for c, (first, second) in zip(cocktails, recipes, strict=True)
    ]
    return paragraph(
        [
            f"A barman robot with two hands, {join_names(HANDS)}, stands at a bar; "
            "both hands are empty",
            f"On the table stand the shaker {SHAKER} and "
            f"{counted(len(shots), 'shot glass', 'shot glasses')}, {join_names(shots)}; "
            "all of them are clean and empty",
            f"The shaker {SHAKER} is at its empty level {LEVELS[0]}; each poured portion raises it "
            f"one level, from {LEVELS[0]} to {LEVELS[1]} to {LEVELS[2]}",
            f"There are three dispensers: {join_names(dispensing)}",
            f"The menu lists {counted(len(cocktails), 'cocktail')}: {join_names(menu)}",
        ]
    )


def _goal(served: list[tuple[str, str]]) -> str:
    pours = [f"{c} in {shot}" for shot, c in served]
    return paragraph(
        [f"Please prepare the cocktails and serve each in its own shot glass: {join_names(pours)}"]
    )


def witness(problem: GeneratedProblem) -> tuple[str, ...]:
    """Build a valid plan: mix each cocktail with the spare glass as a measure, then serve it."""
    parts = {(p, args[0]): args[1] for p, args in problem.init if p.startswith("cocktail-part")}
    dispenser = {args[1]: args[0] for p, args in problem.init if p == "dispenses"}
    served = [args for p, args in problem.goal if p == "contains"]
    spare = next(s for s in problem.objects_of_type("shot") if s not in {g for g, _ in served})
    left, right = HANDS
    l0, l1, l2 = LEVELS
    steps: list[str] = []
    for shot, cocktail in served:
        first, second = parts[("cocktail-part1", cocktail)], parts[("cocktail-part2", cocktail)]
        steps += [
            f"(grasp {left} {spare})",
            f"(fill-shot {spare} {first} {left} {right} {dispenser[first]})",
            f"(pour-shot-to-clean-shaker {spare} {first} {SHAKER} {left} {l0} {l1})",
            f"(clean-shot {spare} {first} {left} {right})",
            f"(fill-shot {spare} {second} {left} {right} {dispenser[second]})",
            f"(pour-shot-to-used-shaker {spare} {second} {SHAKER} {left} {l1} {l2})",
            f"(clean-shot {spare} {second} {left} {right})",
            f"(leave {left} {spare})",
            f"(grasp {left} {SHAKER})",
            f"(shake {cocktail} {first} {second} {SHAKER} {left} {right})",
            f"(pour-shaker-to-shot {cocktail} {shot} {left} {SHAKER} {l2} {l1})",
            f"(empty-shaker {left} {SHAKER} {cocktail} {l1} {l0})",
            f"(clean-shaker {left} {right} {SHAKER})",
            f"(leave {left} {SHAKER})",
        ]
    return tuple(steps)


DOMAIN = BenchmarkDomain(
    name=NAME,
    title="Barman-new",
    description=(
        "A two-handed barman with a shaker, three ingredient dispensers and n+1 shot glasses "
        "prepares n two-ingredient cocktails, each served in a different shot glass."
    ),
    pddl_file="barman_new.pddl",
    pddl_domain_name=NAME,
    min_n=1,
    sweep_ns=tuple(range(2, 11)),
    in_paper_sweep=True,
    optimal_max_n=2,
    build=build,
    witness=witness,
)
