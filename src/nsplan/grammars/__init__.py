"""GBNF grammars that constrain what a model may write, built from the domain and the problem.

Each stage builds its grammar from the domain and the problem at hand, so that a small model
can only write what the stage's checker can parse: ``problem_grammar`` (formulation: problem
PDDL over the domain's predicates and the scene's objects), ``literal_list_grammar`` (the
decomposer's numbered lines of ground literals) and ``plan_grammar`` (one action per line over
the task's actions). They are for llama.cpp-style backends (``LLMRequest(grammar=...)``);
backends that cannot apply them drop them and say so.
"""

from nsplan.grammars.literals import literal_list_grammar
from nsplan.grammars.plan import action_text, gbnf_literal, plan_grammar, step_grammar
from nsplan.grammars.problem import (
    DomainSignature,
    candidate_objects,
    domain_signature,
    problem_grammar,
)

__all__ = [
    "DomainSignature",
    "action_text",
    "candidate_objects",
    "domain_signature",
    "gbnf_literal",
    "literal_list_grammar",
    "plan_grammar",
    "problem_grammar",
    "step_grammar",
]
