"""Read the generators' natural-language texts back into PDDL facts, with regular expressions.

These parsers are written independently of the generators (they only know the phrasing),
so a fact that a text leaves out, or states wrongly, shows up as a difference between the
parsed facts and the problem's ``init`` or ``goal``.
"""

from __future__ import annotations

import re
from collections.abc import Callable

Atom = tuple[str, tuple[str, ...]]
Facts = set[Atom]


def names(listing: str) -> list[str]:
    """Split an English list ``a, b and c`` into its names."""
    return [part.strip() for part in re.split(r",\s*|\s+and\s+", listing) if part.strip()]


def _all(pattern: str, text: str) -> list[tuple[str, ...]]:
    return [tuple(g.lower() for g in m.groups()) for m in re.finditer(pattern, text, re.I)]


def _one(pattern: str, text: str) -> tuple[str, ...]:
    found = _all(pattern, text)
    assert len(found) == 1, f"expected exactly one match of {pattern!r}, found {found}"
    return found[0]


# Blocksworld-new ------------------------------------------------------------------------


def _bwn_relations(text: str) -> Facts:
    facts: Facts = {
        ("on-table", m) for m in _all(r"block (b\d+) stands on the table at position (\w+)", text)
    }
    facts |= {("on", m) for m in _all(r"block (b\d+) is on block (b\d+)", text)}
    return facts


def blocksworld_new_scene(text: str) -> Facts:
    facts = _bwn_relations(text)
    facts |= {("clear", m) for m in _all(r"nothing is on block (b\d+)", text)}
    (listing,) = _one(r"The interim positions ([^.]*) are empty", text)
    facts |= {("clear-table", (p,)) for p in names(listing)}
    if re.search(r"\bhand is empty\b", text):
        facts.add(("hand-empty", ()))
    return facts


def blocksworld_new_goal(text: str) -> Facts:
    return _bwn_relations(text)


# Gripper-new ----------------------------------------------------------------------------


def gripper_new_scene(text: str) -> Facts:
    facts: Facts = set()
    for robot, left, right in _all(r"(robot\d+) has grippers (left\d+) and (right\d+)", text):
        facts |= {("has-gripper", (robot, left)), ("has-gripper", (robot, right))}
    (listing,) = _one(r"The grippers are free: ([^.]*)\.", text)
    facts |= {("free", (g,)) for g in names(listing)}
    facts |= {("at-robot", m) for m in _all(r"(robot\d+) is in (room\d+)", text)}
    facts |= {("at", m) for m in _all(r"(ball\d+) is in (room\d+)", text)}
    return facts


def gripper_new_goal(text: str) -> Facts:
    facts: Facts = {("at", m) for m in _all(r"(ball\d+) (?:to|in) (room\d+)", text)}
    facts |= {("at-robot", m) for m in _all(r"(robot\d+) in (room\d+)", text)}
    return facts


# Barman-new and IPC barman --------------------------------------------------------------


def barman_scene(text: str) -> Facts:
    facts: Facts = set()
    left, right = _one(r"two hands, (\w+) and (\w+), stands at a bar; both hands are empty", text)
    facts |= {("handempty", (left,)), ("handempty", (right,))}
    shaker, listing = _one(
        r"On the table stand the shaker (\w+) and [\w ]+?, ([^;]*); "
        r"all of them are clean and empty",
        text,
    )
    for c in [shaker, *names(listing)]:
        facts |= {("ontable", (c,)), ("clean", (c,)), ("empty", (c,))}
    shaker2, level = _one(r"The shaker (\w+) is at its empty level (\w+)", text)
    facts |= {("shaker-level", (shaker2, level)), ("shaker-empty-level", (shaker2, level))}
    a, b, c = _one(r"from (l\d+) to (l\d+) to (l\d+)", text)
    facts |= {("next", (a, b)), ("next", (b, c))}
    facts |= {("dispenses", m) for m in _all(r"(dispenser\d+) dispenses (ingredient\d+)", text)}
    for cocktail, first, second in _all(
        r"(cocktail\d+) is made of (ingredient\d+) \(first part\) "
        r"and (ingredient\d+) \(second part\)",
        text,
    ):
        facts |= {("cocktail-part1", (cocktail, first)), ("cocktail-part2", (cocktail, second))}
    return facts


def barman_goal(text: str) -> Facts:
    return {("contains", (shot, c)) for c, shot in _all(r"(cocktail\d+) in (shot\d+)", text)}


# IPC blocksworld ------------------------------------------------------------------------


def _bw_relations(text: str) -> Facts:
    facts: Facts = {("ontable", m) for m in _all(r"block (b\d+) is on the table", text)}
    facts |= {("on", m) for m in _all(r"block (b\d+) is on block (b\d+)", text)}
    return facts


def blocksworld_scene(text: str) -> Facts:
    facts = _bw_relations(text)
    facts |= {("clear", m) for m in _all(r"nothing is on block (b\d+)", text)}
    if re.search(r"\bhand is empty\b", text):
        facts.add(("handempty", ()))
    return facts


# IPC gripper ----------------------------------------------------------------------------


def gripper_scene(text: str) -> Facts:
    facts: Facts = {("room", (r,)) for r in _one(r"There are two rooms, (\w+) and (\w+),", text)}
    facts |= {("at-robby", _one(r"Robby is in room (\w+)", text))}
    for g in _one(r"two grippers, (\w+) and (\w+), and both grippers are free", text):
        facts |= {("gripper", (g,)), ("free", (g,))}
    (listing,) = _one(r"There are [\w ]+? balls?, ([^:]*):", text)
    facts |= {("ball", (b,)) for b in names(listing)}
    facts |= {("at", m) for m in _all(r"(ball\d+) is in (room\w)\b", text)}
    return facts


def gripper_goal(text: str) -> Facts:
    return {("at", m) for m in _all(r"(ball\d+) (?:to|in) (room\w)\b", text)}


#: domain name -> (scene parser, goal parser)
PARSERS: dict[str, tuple[Callable[[str], Facts], Callable[[str], Facts]]] = {
    "blocksworld-new": (blocksworld_new_scene, blocksworld_new_goal),
    "gripper-new": (gripper_new_scene, gripper_new_goal),
    "barman-new": (barman_scene, barman_goal),
    "blocksworld": (blocksworld_scene, _bw_relations),
    "gripper": (gripper_scene, gripper_goal),
    "barman": (barman_scene, barman_goal),
}
