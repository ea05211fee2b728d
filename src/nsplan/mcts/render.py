"""A picture of a searched state tree, for people: Graphviz DOT, and PNG/SVG via ``dot``.

Nodes show how their state differs from their parent's (``+`` added, ``-`` deleted atoms) and
their visit count and value; goal nodes are double circles. Edges show the action, its weight
(summed log-probability or frequency log-weight), how many samples agree and the child's
visits; the path the search returned is drawn bold red. The DOT text is deterministic.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from nsplan.mcts.search import SearchResult
from nsplan.mcts.tree import StateTree, state_difference
from nsplan.model import atom_str

__all__ = ["render_images", "tree_dot", "write_tree"]

_MAX_FACTS = 6  # facts shown per node; the rest is summarised as "+k more"


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def tree_dot(tree: StateTree, result: SearchResult | None = None, *, title: str = "") -> str:
    """Return the tree as DOT text, with the search's statistics and chosen path if given."""
    chosen = set(result.path) if result is not None and result.found else set()
    visits = result.visits if result is not None else (0,) * len(tree.nodes)
    values = result.values if result is not None else (0.0,) * len(tree.nodes)
    out = [
        "digraph mcts {",
        "  rankdir=TB;",
        '  node [shape=box, fontname="monospace", fontsize=9];',
        '  edge [fontname="monospace", fontsize=8];',
    ]
    if title:
        out.append(f"  label={_quote(title)}; labelloc=t;")
    for node in tree.nodes:
        if node.parent is None:
            head = [f"s_i: {len(node.state)} facts"]
        else:
            added, deleted = state_difference(tree.nodes[node.parent].state, node.state)
            diff = [f"+{atom_str(a)}" for a in added] + [f"-{atom_str(a)}" for a in deleted]
            head = diff[:_MAX_FACTS] + (
                [f"({len(diff) - _MAX_FACTS} more)"] if len(diff) > _MAX_FACTS else []
            )
        n_vis = visits[node.id]
        mean = values[node.id] / n_vis if n_vis else 0.0
        label = "\n".join(
            [f"#{node.id}", *head, f"N={n_vis} Q={values[node.id]:.3g} mean={mean:.3g}"]
        )
        attrs = [f"label={_quote(label)}"]
        if node.is_goal:
            attrs.append("peripheries=2")
            attrs.append('style=filled, fillcolor="#d9f2d9"')
        if node.id in chosen:
            attrs.append('color="#cc0000", penwidth=2')
        out.append(f"  n{node.id} [{', '.join(attrs)}];")
    for edge in tree.edges:
        label = f"{edge.action}\nw={edge.weight:.3g} x{edge.count} N={visits[edge.child]}"
        attrs = [f"label={_quote(label)}"]
        if edge.parent in chosen and edge.child in chosen:
            attrs.append('color="#cc0000", penwidth=2.5, fontcolor="#cc0000"')
        out.append(f"  n{edge.parent} -> n{edge.child} [{', '.join(attrs)}];")
    out.append("}")
    return "\n".join(out) + "\n"


def render_images(dot_path: Path, formats: tuple[str, ...] = ("svg", "png")) -> tuple[Path, ...]:
    """Render ``dot_path`` with Graphviz's ``dot`` beside it; return what was written.

    Returns nothing when ``dot`` is not installed (the DOT file alone still shows the tree),
    or for a format ``dot`` fails on; a picture is a convenience, never a reason to fail.
    """
    exe = shutil.which("dot")
    if exe is None:
        return ()
    written = []
    for fmt in formats:
        target = dot_path.with_suffix(f".{fmt}")
        try:
            subprocess.run(
                [exe, f"-T{fmt}", "-o", str(target), str(dot_path)],
                check=True,
                capture_output=True,
                timeout=60,
            )
        except (OSError, subprocess.SubprocessError):
            continue
        written.append(target)
    return tuple(written)


def write_tree(
    directory: Path,
    stem: str,
    tree: StateTree,
    result: SearchResult | None,
    *,
    title: str = "",
    images: bool = True,
) -> tuple[Path, ...]:
    """Write ``stem.dot`` (and ``.svg``/``.png`` when ``dot`` exists) into ``directory``.

    The DOT file is written through a temporary name, so a crash never leaves half a file.
    Returns the paths written, the DOT file first.
    """
    directory.mkdir(parents=True, exist_ok=True)
    dot_path = directory / f"{stem}.dot"
    tmp = directory / f".{stem}.dot.tmp"
    tmp.write_text(tree_dot(tree, result, title=title), encoding="utf-8")
    tmp.replace(dot_path)
    return (dot_path, *(render_images(dot_path) if images else ()))
