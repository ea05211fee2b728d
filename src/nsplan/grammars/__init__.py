"""GBNF grammars that constrain a language model's answers to what a stage can parse.

Each stage builds its grammar from the domain and the problem at hand, so that a small model
can only write names the checker will accept (see ``nsplan.llm.LLMRequest.grammar``).
"""

from nsplan.grammars.problem import (
    DomainSignature,
    candidate_objects,
    domain_signature,
    problem_grammar,
)

__all__ = ["DomainSignature", "candidate_objects", "domain_signature", "problem_grammar"]
