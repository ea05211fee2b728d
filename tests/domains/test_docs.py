"""README's benchmark-domain examples are real generator output, so they cannot drift."""

from __future__ import annotations

import re
from pathlib import Path

from nsplan.domains import get_domain

DOC = Path(__file__).parent.parent.parent / "README.md"


def test_every_documented_example_is_what_the_generator_writes() -> None:
    """Each example's PDDL, scene and goal text in README equal a fresh generation."""
    text = DOC.read_text()
    names = re.findall(r"^#### .*: `([\w-]+-n\d+-s\d+-i\d+)`$", text, re.M)
    assert {n.rsplit("-n", 1)[0] for n in names} == {"blocksworld-new", "gripper-new", "barman-new"}
    for name in names:
        m = re.fullmatch(r"(.+)-n(\d+)-s(\d+)-i(\d+)", name)
        assert m is not None
        domain, n, seed, index = m.group(1), int(m.group(2)), int(m.group(3)), int(m.group(4))
        p = get_domain(domain).generate(n, seed, index)
        assert f"```pddl\n{p.problem_pddl}```" in text, name
        assert f"> {p.scene_text}\n" in text, name
        assert f"> {p.goal_text}\n" in text, name
