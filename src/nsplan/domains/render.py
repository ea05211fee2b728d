"""Write a generated problem as PDDL text, deterministically, through ``nsplan.pddl.writer``.

The generators need a writer that depends only on the facts handed to it (not on a parsed
``Task`` or on any set ordering), so that the same problem is always the same bytes. There is
one ``Atom`` type (``nsplan.model.Atom``) and one writer; this module re-exports them under
the names the generators use.
"""

from __future__ import annotations

from nsplan.pddl.writer import Atom, atom_str, render_problem

__all__ = ["Atom", "atom_text", "render_problem"]

#: Write one atom as PDDL: ``(on b1 b2)`` (the name the generators have always used).
atom_text = atom_str
