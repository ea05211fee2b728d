"""Ask a language model to write the robot program, as the paper does (III-C, V-C).

The prompt gives the plan and the primitives' signatures, with the rule for each action
schema written as an example (``(unstack ?b1 ?b2) -> pick(b1)``): the paper's primitives
come with their documentation, and this is it. A GBNF grammar fixes the shape of the answer
(exactly one primitive call per plan step, arguments drawn from the task's objects), which
backends that honour grammars apply; the answer still goes through the full check, so the
grammar only saves the model from writing ill-formed Python, never from being wrong.
"""

from __future__ import annotations

from nsplan.llm import ChatMessage, LanguageModel, LLMRequest
from nsplan.model import Plan, Task
from nsplan.robot.primitives import PrimitiveSet


def build_prompt(task: Task, plan: Plan, prims: PrimitiveSet) -> tuple[ChatMessage, ...]:
    """Write the system and user messages: primitives, action rules, then the plan."""
    sigs = "\n".join(f"- {p.signature()}: {p.doc}" for p in prims.primitives)
    rules = []
    for action in sorted(prims.rules):
        rule = prims.rules[action]
        params = [p.name for p in task.schemas[action].params]
        args = [f'"{a}"' if isinstance(a, str) else params[a].lstrip("?") for a in rule.args]
        rules.append(f"- ({action} {' '.join(params)}) -> {rule.primitive}({', '.join(args)})")
    system = (
        "You translate a robot's PDDL plan into a Python program. The program may only call "
        "these primitives, one call per plan step, in the plan's order, with the objects as "
        f"string literals:\n{sigs}\nEach action becomes this call:\n" + "\n".join(rules)
    )
    steps = "\n".join(str(s) for s in plan.steps)
    user = f"Plan:\n{steps}\nWrite the program, one call per line, nothing else."
    return (ChatMessage("system", system), ChatMessage("user", user))


def build_grammar(task: Task, plan: Plan, prims: PrimitiveSet) -> str:
    """Write a GBNF grammar for exactly ``len(plan)`` lines of well-formed primitive calls."""
    names = sorted(set(task.objects) | set(prims.literals))
    obj = " | ".join(f'"\\"{n}\\""' for n in names)
    rules = []
    for i, prim in enumerate(prims.primitives):
        inner = ' ", " '.join("obj" for _ in prim.params)
        body = f'"{prim.name}(" {inner} ")"' if prim.params else f'"{prim.name}()"'
        rules.append(f"c{i} ::= {body}")
    calls = " | ".join(f"c{i}" for i in range(len(prims.primitives)))
    lines = " ".join("line" for _ in range(max(1, len(plan))))
    return "\n".join(
        [f"root ::= {lines}", 'line ::= call "\\n"', f"call ::= {calls}", *rules, f"obj ::= {obj}"]
    )


def ask_model(
    model: LanguageModel,
    task: Task,
    plan: Plan,
    prims: PrimitiveSet,
    *,
    max_tokens_per_step: int = 24,
) -> str:
    """Return the model's program text for ``plan`` (greedy, grammar-constrained)."""
    request = LLMRequest(
        messages=build_prompt(task, plan, prims),
        temperature=0.0,
        max_tokens=max(16, max_tokens_per_step * len(plan)),
        grammar=build_grammar(task, plan, prims),
    )
    completion = model.complete(request)
    return completion.samples[0].text if completion.samples else ""
