"""Small helpers for the natural-language scene and goal texts of the generators.

The texts stand in for what a camera-plus-LLM step and a user would say, so they read as
English, but every fact is written with a fixed phrase (``block b3 is on block b1``) and
lists always look like ``a, b and c``: tests parse the texts back into PDDL facts with
regular expressions, which is how they check that nothing was left out.
"""

from __future__ import annotations

from collections.abc import Sequence

_NUMBER_WORDS = (
    "no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
)  # fmt: skip


def join_names(names: Sequence[str]) -> str:
    """Join names as English does: ``a``, ``a and b``, ``a, b and c``."""
    if not names:
        return ""
    if len(names) == 1:
        return names[0]
    return f"{', '.join(names[:-1])} and {names[-1]}"


def count_word(count: int) -> str:
    """Spell small counts as words (``six``) and larger ones as digits (``12``)."""
    return _NUMBER_WORDS[count] if 0 <= count < len(_NUMBER_WORDS) else str(count)


def counted(count: int, singular: str, plural: str | None = None) -> str:
    """Write ``one block``, ``three blocks``, ``12 shot glasses``."""
    word = singular if count == 1 else (plural or f"{singular}s")
    return f"{count_word(count)} {word}"


def sentence(text: str) -> str:
    """Capitalise the first letter and end with a full stop, leaving names untouched."""
    text = text.strip()
    if not text:
        return ""
    if text[-1] not in ".!?":
        text += "."
    return text[0].upper() + text[1:]


def paragraph(parts: Sequence[str]) -> str:
    """Join clauses into sentences separated by single spaces."""
    return " ".join(sentence(p) for p in parts if p.strip())
