"""A GBNF grammar for problem PDDL over one domain's predicates and types and a scene's objects.

The grammar is what lets a 135M-parameter model write a problem that parses: it fixes the
layout (``define``, ``:domain``, ``:objects``, ``:init``, ``:goal (and ...)``), allows only the
domain's predicates with their arity, only the domain's types in declarations, and only the
object names the scene mentions as arguments. It does not (cannot, in a context-free grammar)
make the init true to the scene or tie arguments to the objects declared in the same answer;
the checker after the model (``nsplan.pddl.parse_task``) still decides.

Which names are objects: a scene is free text, so ``candidate_objects`` takes the identifiers
that contain a digit (``b1``, ``shot3``, ``room4``, ``l0``) plus any word of the scene that the
one-shot example or the domain uses as an object or constant (``left``, ``right``). Each
candidate's type is guessed from the example (an object of the same name, or of the same
letter stem: ``b7`` is a ``block`` when the example declares ``b1 - block``) or from a type
named like its stem (``ball2`` is a ``ball``); a name whose type stays unknown may stand for an
argument of any type. With no candidate at all the grammar falls back to any name token.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass

from nsplan.model.domain import Domain, type_ancestors

__all__ = ["DomainSignature", "candidate_objects", "domain_signature", "problem_grammar"]

_NAME_WITH_DIGIT = re.compile(r"(?<![a-z0-9_-])([a-z][a-z0-9_-]*\d[a-z0-9_]*)(?![a-z0-9_])")
_WORD = re.compile(r"[a-z][a-z0-9_-]*")
_STEM = re.compile(r"^([a-z_-]*[a-z])\d+$")


@dataclass(frozen=True, slots=True)
class DomainSignature:
    """What a problem may name in one domain: types, predicates with argument types, constants.

    ``types`` is ``(type, parent)`` pairs (parent None for a top type); ``predicates`` is
    ``(name, ((types of arg 1), (types of arg 2), ...))`` pairs, several types meaning
    ``either``. Sorted, so grammars and prompts do not depend on hash order.
    """

    name: str
    types: tuple[tuple[str, str | None], ...]
    predicates: tuple[tuple[str, tuple[tuple[str, ...], ...]], ...]
    constants: tuple[tuple[str, str], ...]

    @property
    def typed(self) -> bool:
        """Tell whether the domain declares types (else objects are written untyped)."""
        return bool(self.types)

    def subtypes(self, typ: str) -> frozenset[str]:
        """Return ``typ`` and every type below it."""
        parents = dict(self.types)
        return frozenset(t for t in set(parents) | {"object"} if typ in type_ancestors(parents, t))


def domain_signature(domain: Domain | str) -> DomainSignature:
    """Read off what a problem of ``domain`` may name (domain text is parsed and checked first).

    Raises PDDLSyntaxError/PDDLSemanticError for domain text that does not parse or check.
    """
    if isinstance(domain, str):
        from nsplan.pddl import parse_domain

        domain = parse_domain(domain)
    return DomainSignature(
        name=domain.name,
        types=tuple(sorted(domain.types.items())),
        predicates=tuple(sorted(domain.predicates.items())),
        constants=tuple(sorted(domain.constants.items())),
    )


def _stem(name: str) -> str | None:
    m = _STEM.match(name)
    return m.group(1) if m else None


def candidate_objects(
    scene: str,
    signature: DomainSignature,
    example_objects: Mapping[str, str] | None = None,
) -> dict[str, str | None]:
    """Return the scene's likely object names, in order of first mention, with guessed types.

    See the module docstring for the reading. Domain constants are left out (the domain
    declares them); a type is None when no guess fits.
    """
    text = scene.lower()
    example = dict(example_objects or {})
    constants = dict(signature.constants)
    types = {t for t, _ in signature.types}
    stems: dict[str, str | None] = {}
    for obj, typ in sorted(example.items()):
        stem = _stem(obj)
        if stem is not None:
            # A stem used for two types in the example says nothing.
            stems[stem] = typ if stems.get(stem, typ) == typ else None
    found: dict[int, str] = {}
    for m in _NAME_WITH_DIGIT.finditer(text):
        found.setdefault(m.start(), m.group(1))
    for m in _WORD.finditer(text):
        if m.group(0) in example:
            found.setdefault(m.start(), m.group(0))
    result: dict[str, str | None] = {}
    for _, name in sorted(found.items()):
        name = name.strip("-_")
        if not name or name in result or name in constants:
            continue
        stem = _stem(name)
        guess = example.get(name) or (stems.get(stem) if stem else None)
        if guess is None and stem in types:
            guess = stem
        result[name] = guess
    return result


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _rule(name: str) -> str:
    return re.sub(r"[^a-z0-9-]", "-", name.lower())


def problem_grammar(
    signature: DomainSignature,
    objects: Mapping[str, str | None],
    *,
    max_goal: int | None = None,
) -> str:
    """Return a GBNF grammar for one problem of ``signature`` over the candidate ``objects``.

    ``objects`` maps each candidate name to its guessed type or None (see
    ``candidate_objects``); an empty mapping allows any name token. The layout is exactly
    what ``nsplan.pddl.write_problem`` writes (the prompt's example is shown in that form):
    one ``NAMES - TYPE`` line per type in sorted order, initial facts grouped by predicate in
    sorted order, each predicate at most as many times as it has distinct candidate atoms
    (a 0-ary fact once), and the goal as a conjunction on one line of at most ``max_goal``
    facts. The per-predicate bounds are what stop a small model that repeats one fact.
    """
    n_obj = max(len(objects), 4)
    cap = 3 * n_obj + 4
    max_goal = max_goal if max_goal is not None else min(2 * n_obj + 4, 120)
    rules: dict[str, str] = {}  # in insertion order: the grammar text depends on it
    _atom_rules(rules, signature, objects, cap)
    _declaration_rules(rules, signature, objects, n_obj, cap)
    # llama.cpp ends a rule at a newline outside parentheses: the root is one line.
    head = [
        f'root ::= "(define (problem " pname ")" nl "  (:domain {signature.name})" nl '
        '"  (:objects" decls nl "  )" nl "  (:init" init nl "  )" nl '
        f'"  (:goal (and" (" " atom){{1,{max_goal}}} "))" nl ")"',
        "pname ::= [a-z] [a-z0-9_-]{0,30}",
        'nl ::= "\\n"',
        'ws ::= "\\n    "',
        "anyname ::= [a-z] [a-z0-9_-]{0,20}",
    ]
    body = [f"{name} ::= {rhs}" for name, rhs in rules.items()]
    return "\n".join(head + body) + "\n"


def _fillers(signature: DomainSignature, objects: Mapping[str, str | None], typ: str) -> list[str]:
    """Return the names that may fill an argument of ``typ``: its (sub)types' and the unknown."""
    sub = signature.subtypes(typ)
    return [o for o, t in objects.items() if t is None or t in sub or not signature.typed] + [
        c for c, t in signature.constants if t in sub
    ]


def _arg_rule(
    rules: dict[str, str],
    signature: DomainSignature,
    objects: Mapping[str, str | None],
    types_: tuple[str, ...],
    cap: int,
) -> tuple[str, int] | None:
    """Add the rule for an argument of ``types_``; return its name and how many names fit."""
    if not objects:
        return "anyname", cap
    key = "arg-" + "-or-".join(_rule(t) for t in types_)
    names = sorted({n for t in types_ for n in _fillers(signature, objects, t)})
    if not names:
        return None
    rules[key] = " | ".join(_quote(n) for n in names)
    return key, len(names)


def _atom_rules(
    rules: dict[str, str],
    signature: DomainSignature,
    objects: Mapping[str, str | None],
    cap: int,
) -> None:
    """Add one rule per writable predicate, ``atom`` (any of them) and ``init`` (bounded)."""
    init_parts: list[str] = []
    atoms: list[str] = []
    for pred, params in signature.predicates:
        parts = [_quote(f"({pred}")]
        count = 1
        for param_types in params:
            a = _arg_rule(rules, signature, objects, param_types, cap)
            if a is None:
                break  # no candidate can fill an argument: the predicate cannot be written
            parts += ['" "', a[0]]
            count *= a[1]
        else:
            parts.append('")"')
            rname = f"atom-{_rule(pred)}"
            rules[rname] = " ".join(parts)
            atoms.append(rname)
            init_parts.append(f"(ws {rname}){{0,{min(count, cap)}}}")
    rules["atom"] = " | ".join(atoms) if atoms else '"(" anyname ")"'
    rules["init"] = " ".join(init_parts) if init_parts else '""'


def _declaration_rules(
    rules: dict[str, str],
    signature: DomainSignature,
    objects: Mapping[str, str | None],
    n_obj: int,
    cap: int,
) -> None:
    """Add ``decls``: one ``NAMES - TYPE`` line per type, or one untyped line of names."""
    free = not objects
    if not signature.typed:
        if free:
            rules["decls"] = f'ws anyname (" " anyname){{0,{cap}}}'
        else:
            rules["objname"] = " | ".join(_quote(o) for o in sorted(objects))
            rules["decls"] = f'ws objname (" " objname){{0,{n_obj}}}'
        return
    decls = []
    for typ in sorted(t for t, _ in signature.types):
        if free:
            names_rule = "anyname"
        else:
            fits = [o for o, t in objects.items() if t is None or t == typ]
            if not fits:
                continue
            names_rule = f"name-{_rule(typ)}"
            rules[names_rule] = " | ".join(_quote(o) for o in sorted(fits))
        rname = f"decl-{_rule(typ)}"
        rules[rname] = f'{names_rule} (" " {names_rule}){{0,{n_obj}}} " - {typ}"'
        decls.append(f"(ws {rname})?")
    rules["decls"] = " ".join(decls) if decls else '""'
