"""The pure object and static-fact helpers, and the import order they allow."""

from __future__ import annotations

import ast
from pathlib import Path

import nsplan.model
from nsplan.model.objects import objects_of_type, static_facts

MODEL = Path(nsplan.model.__file__).parent


def test_objects_of_type_lists_subtypes_under_their_ancestors() -> None:
    """An object is listed under its type and every ancestor, sorted by name."""
    supertypes = {
        "object": frozenset({"object"}),
        "vehicle": frozenset({"vehicle", "object"}),
        "truck": frozenset({"truck", "vehicle", "object"}),
    }
    objects = {"t2": "truck", "t1": "truck", "v": "vehicle", "x": "object"}
    got = objects_of_type(objects, supertypes)
    assert got["truck"] == ("t1", "t2")
    assert got["vehicle"] == ("t1", "t2", "v")
    assert got["object"] == ("t1", "t2", "v", "x")


def test_objects_of_an_undeclared_type_count_as_that_type_and_object() -> None:
    """A lenient problem's object of an unknown type still grounds (as itself and object)."""
    got = objects_of_type({"a": "thing"}, {"object": frozenset({"object"})})
    assert got == {"object": ("a",), "thing": ("a",)}


def test_static_facts_keep_only_static_predicates() -> None:
    """Facts of predicates some action changes are not static."""
    init = {("road", ("a", "b")), ("at", ("t", "a"))}
    assert static_facts(init, frozenset({"road"})) == frozenset({("road", ("a", "b"))})


def _imported(path: Path) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
    return names


def test_grounding_and_text_never_import_the_task() -> None:
    """The task calls grounding and the writer; they must not import it back, even lazily."""
    for name in ("grounding.py", "text.py", "objects.py"):
        assert "nsplan.model.task" not in _imported(MODEL / name), name
