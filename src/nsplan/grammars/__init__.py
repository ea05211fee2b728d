"""GBNF grammars that constrain what a model may write, built from the domain and the problem.

``literal_list_grammar(task)`` admits numbered lines of ground literals (the decomposer's
answer). The lead merges this file with the plan grammar's ``__init__``.
"""

from nsplan.grammars.literals import literal_list_grammar

__all__ = ["literal_list_grammar"]
