"""The natural-language texts state every object and every fact, and can be read back."""

from __future__ import annotations

import re

import pytest

from domains.nl_parse import PARSERS, names
from nsplan.domains import BenchmarkDomain, GeneratedProblem, get_domain
from nsplan.domains.texts import counted, join_names, paragraph, sentence


def test_scene_text_states_exactly_the_initial_facts(
    sampled: tuple[BenchmarkDomain, GeneratedProblem],
) -> None:
    """Parsing the scene description gives back every initial fact, and nothing else."""
    d, p = sampled
    parse_scene, _ = PARSERS[d.name]
    assert parse_scene(p.scene_text) == set(p.init)


def test_goal_text_states_exactly_the_goal_facts(
    sampled: tuple[BenchmarkDomain, GeneratedProblem],
) -> None:
    """Parsing the goal instruction gives back every goal relation, and nothing else."""
    d, p = sampled
    _, parse_goal = PARSERS[d.name]
    assert parse_goal(p.goal_text) == set(p.goal)


def test_scene_text_mentions_every_object(
    sampled: tuple[BenchmarkDomain, GeneratedProblem],
) -> None:
    """Every declared object is named in the scene description (as a whole word)."""
    _, p = sampled
    for name, _ in p.objects:
        assert re.search(rf"\b{re.escape(name)}\b", p.scene_text), name


def test_goal_text_mentions_every_object_of_a_goal_fact(
    sampled: tuple[BenchmarkDomain, GeneratedProblem],
) -> None:
    """Every object that occurs in a goal relation is named in the goal instruction."""
    _, p = sampled
    for _, args in p.goal:
        for name in args:
            assert re.search(rf"\b{re.escape(name)}\b", p.goal_text), name


def test_texts_are_plain_sentences(sampled: tuple[BenchmarkDomain, GeneratedProblem]) -> None:
    """Texts are single-spaced sentences with no PDDL syntax left in them."""
    _, p = sampled
    for text in (p.scene_text, p.goal_text):
        assert "(" not in text.replace("(first part)", "").replace("(second part)", "")
        assert "  " not in text and "\n" not in text
        assert text.endswith(".")


def test_blocksworld_new_example_reads_as_the_paper_describes() -> None:
    """A small Blocksworld-new scene speaks of stacks, table positions and interim positions."""
    p = get_domain("blocksworld-new").generate(3, 0, 0)
    assert "stands on the table at position t1" in p.scene_text
    assert "The interim positions p1, p2, p3, p4, p5 and p6 are empty." in p.scene_text
    assert p.goal_text.startswith("Please rearrange the blocks of each stack in place")


@pytest.mark.parametrize(
    ("items", "text"),
    [([], ""), (["a"], "a"), (["a", "b"], "a and b"), (["a", "b", "c"], "a, b and c")],
)
def test_join_names_and_back(items: list[str], text: str) -> None:
    """Lists are written as English lists, and the test parser splits them back."""
    assert join_names(items) == text
    assert names(text) == items


def test_counts_and_sentences() -> None:
    """Small counts are words, larger ones digits; sentences get a capital and a full stop."""
    assert counted(1, "block") == "one block"
    assert counted(6, "shot glass", "shot glasses") == "six shot glasses"
    assert counted(12, "ball") == "12 balls"
    assert sentence("the hand is empty") == "The hand is empty."
    assert paragraph(["a b", "", "c d."]) == "A b. C d."
