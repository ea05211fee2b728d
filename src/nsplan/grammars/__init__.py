"""GBNF grammars that constrain what a model may write, built from the domain and the problem.

``plan_grammar(task)`` admits one action per line over the task's actions (see
``nsplan.grammars.plan``); ``literal_list_grammar(task)`` admits numbered lines of ground
literals (the decomposer's answer). The grammars are for llama.cpp-style backends
(``LLMRequest(grammar=...)``); backends that cannot apply them drop them and say so.
"""

from nsplan.grammars.literals import literal_list_grammar
from nsplan.grammars.plan import gbnf_literal, plan_grammar

__all__ = ["gbnf_literal", "literal_list_grammar", "plan_grammar"]
