"""Strongly connected components, shared by derived-predicate stratification and goal agendas."""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterable
from typing import TypeVar

__all__ = ["strongly_connected_components"]

T = TypeVar("T", bound=Hashable)


def strongly_connected_components(
    nodes: Iterable[T], successors: Callable[[T], Iterable[T]]
) -> list[list[T]]:
    """Return the components of the graph ``v -> w for w in successors(v)``, sinks first.

    Tarjan's algorithm: a component comes out after every component it reaches, so the
    list is in reverse topological order. Nodes are visited in the order given and
    successors in the order returned, so pass both sorted for an order that never depends
    on the hash seed; members of a component are in the order they left the stack.
    """
    index: dict[T, int] = {}
    low: dict[T, int] = {}
    on_stack: set[T] = set()
    stack: list[T] = []
    components: list[list[T]] = []
    counter = 0

    def visit(v: T) -> None:
        nonlocal counter
        index[v] = low[v] = counter
        counter += 1
        stack.append(v)
        on_stack.add(v)
        for w in successors(v):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp: list[T] = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            components.append(comp)

    for v in nodes:
        if v not in index:
            visit(v)
    return components
