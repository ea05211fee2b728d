"""A GBNF grammar for plans: one ``(name arg1 ... argk)`` action per line.

llama.cpp (the embedded backend, and llama.cpp's HTTP server behind ``openai:``) masks every
token that would leave the grammar, so a small model that can barely spell an action still
writes only actions the task has. The grammar says nothing about preconditions: those are
checked afterwards, in the state tree, exactly as the paper's post-validity check does.

Two forms:

- ``ground=True``: every line is one of the task's ground actions (``task.ground_all()``, the
  actions reachable in the delete relaxation from ``task.init``), sorted, so the text is the
  same on every run whatever ``PYTHONHASHSEED`` is. Alternatives are grouped per action name
  (one rule per schema) so that the grammar stays a small trie rather than one flat list.
- ``ground=False``: every line is a schema name followed by objects of each parameter's type
  (typed alternatives, ``either`` types as a union). Looser, but its size grows with the
  number of objects, not with the number of ground actions.

With ``first_applicable=True`` (ground form only) the first line is further restricted to
the actions applicable in ``task.init``: a static grammar cannot follow the state past the
first step, but the first step is where a small model most often goes wrong, and an
inapplicable first action drops its whole sample. This goes beyond the paper (which checks
preconditions only after sampling); the planner offers it as ``constrain="grammar-first"``.

The model stops by ending its turn (llama.cpp allows end-of-generation once the grammar is
in an accepting state, i.e. right after any complete action, with or without its line's
newline) or by reaching ``max_lines`` lines. The newline is optional at the end because a
model that ends its plan with ``...)<|im_end|>``, as the tuned policy learned to, would
otherwise be forced to write a newline it never saw before its end of turn, and then keeps
writing actions (measured: every sample of the policy ran to ``max_lines``).
At least one line is required: an empty plan is never a useful sample.
"""

from __future__ import annotations

from collections.abc import Sequence

from nsplan.errors import ConfigError
from nsplan.model import GroundAction, Task

__all__ = ["action_text", "gbnf_literal", "plan_grammar", "step_grammar"]


def gbnf_literal(text: str) -> str:
    """Quote ``text`` as a GBNF string literal (backslash, quote and newline escaped)."""
    escaped = text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
    return f'"{escaped}"'


def _alternatives(texts: list[str]) -> str:
    return " | ".join(gbnf_literal(t) for t in texts)


def plan_grammar(
    task: Task, *, ground: bool = True, max_lines: int = 40, first_applicable: bool = False
) -> str:
    """Return a GBNF grammar of plans for ``task``: 1..``max_lines`` action lines.

    Raises ``ConfigError`` when ``max_lines`` is below 1, when ``first_applicable`` is asked
    of the lifted form or no action applies in ``task.init``, or when the task has no action
    to write (a grammar with no alternative would not parse in llama.cpp).
    """
    if max_lines < 1:
        raise ConfigError(f"max_lines must be at least 1, not {max_lines}")
    if first_applicable and not ground:
        raise ConfigError("first_applicable needs the ground form of the plan grammar")
    rules: list[str] = []
    heads: list[str] = []
    if ground:
        by_name: dict[str, list[str]] = {}
        for action in task.ground_all():
            by_name.setdefault(action.name, []).append(" ".join((action.name, *action.args)))
        for i, name in enumerate(sorted(by_name)):
            rule = f"act{i}"
            heads.append(rule)
            rules.append(f"{rule} ::= {_alternatives(sorted(by_name[name]))}")
    else:
        type_rules: dict[tuple[str, ...], str] = {}
        for i, name in enumerate(sorted(task.schemas)):
            schema = task.schemas[name]
            parts = [gbnf_literal(name)]
            usable = True
            for param in schema.params:
                types = tuple(sorted(param.types))
                rule_name = type_rules.get(types)
                if rule_name is None:
                    objs = sorted({o for t in types for o in task.objects_of_type.get(t, ())})
                    if not objs:
                        usable = False
                        break
                    rule_name = f"obj{len(type_rules)}"
                    type_rules[types] = rule_name
                    rules.append(f"{rule_name} ::= {_alternatives(objs)}")
                parts.append(f'" " {rule_name}')
            if usable:
                heads.append(f"act{i}")
                rules.append(f"act{i} ::= {' '.join(parts)}")
    if not heads:
        raise ConfigError(f"task {task.name!r} has no action a plan grammar could offer")
    more = f' ("\\n" step){{0,{max_lines - 1}}}' if max_lines > 1 else ""
    top = [
        f'root ::= step{more} "\\n"?',
        'step ::= "(" action ")"',
        f"action ::= {' | '.join(heads)}",
    ]
    if first_applicable:
        firsts = sorted(
            " ".join((a.name, *a.args)) for a in task.ground_all() if a.applicable(task.init)
        )
        if not firsts:
            raise ConfigError(f"no action applies in the initial state of {task.name!r}")
        top = [
            f'root ::= first{more} "\\n"?',
            f'first ::= "(" ({_alternatives(firsts)}) ")"',
            *top[1:],
        ]
    return "\n".join(top + rules) + "\n"


def action_text(action: GroundAction) -> str:
    """Return the plan line of ``action``: ``(name arg ...)``, as the plan grammar spells it."""
    return "(" + " ".join((action.name, *action.args)) + ")"


def step_grammar(actions: Sequence[GroundAction], *, first: bool, may_end: bool = True) -> str:
    """Return a GBNF grammar for one plan line: one of ``actions`` (sorted), or the end.

    For ``constrain="applicable"`` (``nsplan.mcts.stepwise``): the caller passes the actions
    applicable in the state its prefix reached, so every line the model writes is applicable.
    The first line is just the action; a later line continues an assistant turn that ends
    with the previous action, so it starts with its newline, and it is optional: a model may
    end its turn instead (the empty continuation is the end marker), as it may after any
    action under ``plan_grammar``; ``may_end=False`` takes that choice away (the plan goes
    on until its subgoal holds: ``constrain="applicable-to-goal"``). Raises ``ConfigError``
    without an action to offer.
    """
    if not actions:
        raise ConfigError("a step grammar needs at least one action to offer")
    texts = sorted({action_text(a)[1:-1] for a in actions})
    line = f'"(" ({_alternatives(texts)}) ")"'
    if first:
        return f"root ::= {line}\n"
    return f'root ::= ("\\n" {line})?\n' if may_end else f'root ::= "\\n" {line}\n'
