"""A GBNF grammar for subgoal lists: numbered lines of ground literals over known names.

The decomposer asks the model for ordered subgoals, one per line, each a conjunction of
ground literals. Constrained by this grammar (llama.cpp masks every other token), a small
model can only name the task's predicates with objects of the right types, so what is
left to check afterwards is meaning (does the subgoal hold already, is it reachable), not
spelling. Static predicates are left out: a subgoal over facts no action changes is either
true already or unreachable, never useful.
"""

from __future__ import annotations

from nsplan.errors import ConfigError
from nsplan.model import Task

__all__ = ["literal_list_grammar"]


def _q(text: str) -> str:
    escaped = text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
    return f'"{escaped}"'


def literal_list_grammar(
    task: Task, *, max_subgoals: int = 12, max_literals: int = 6, negation: bool = False
) -> str:
    """Return the GBNF of an answer: 1..``max_subgoals`` lines ``N. (lit) (lit) ...``.

    Each line holds 1..``max_literals`` literals; ``negation`` also admits ``(not (p ..))``.
    Object alternatives are sorted, so the text does not depend on ``PYTHONHASHSEED``.
    """
    if max_subgoals < 1 or max_literals < 1:
        raise ConfigError("max_subgoals and max_literals must be at least 1")
    rules: list[str] = []
    type_rules: dict[tuple[str, ...], str] = {}
    heads: list[str] = []
    static = task.static_predicates
    for pred in sorted(task.predicates):
        if pred in static:
            continue
        parts = [_q(f"({pred}")]
        for arg_types in task.predicates[pred]:
            key = tuple(sorted(arg_types))
            rule = type_rules.get(key)
            if rule is None:
                objs = sorted({o for t in key for o in task.objects_of_type.get(t, ())})
                if not objs:
                    parts = []
                    break
                rule = f"obj{len(type_rules)}"
                type_rules[key] = rule
                rules.append(f"{rule} ::= {' | '.join(_q(o) for o in objs)}")
            parts += ['" "', rule]
        if not parts:
            continue
        head = f"p{len(heads)}"
        heads.append(head)
        rules.append(f'{head} ::= {" ".join(parts)} ")"')
    if not heads:
        raise ConfigError("the task has no predicate an action changes: nothing to write")
    rules.append(f"atom ::= {' | '.join(heads)}")
    lit = 'atom | "(not " atom ")"' if negation else "atom"
    rules.append(f"lit ::= {lit}")
    more = " ".join(['(" " lit)?'] * (max_literals - 1))
    rules.append(f'line ::= [1-9] [0-9]? ". " lit {more} "\\n"')
    lines = " ".join(["line?"] * (max_subgoals - 1))
    return "\n".join([f"root ::= line {lines}", *rules]) + "\n"
