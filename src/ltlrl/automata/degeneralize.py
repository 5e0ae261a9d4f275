"""Degeneralisation: an LDGBA with K acceptance sets → an LDBA with one (round counter).

The paper's Fig. 4 compares the E-LDGBA's dense reward with an LDBA's. The LDBA keeps
the shape (deterministic initial component, ε-jumps, deterministic accepting part):
each accepting-component state q becomes (q, i), where i is the next set awaited. On
an edge with marks M the counter skips every awaited set in M in order; the edge is
accepting (set 0) when the counter wraps past K-1, and it restarts at 0.
"""

from __future__ import annotations

from ltlrl.automata.ldgba import LDGBA, Edge


def _advance(i: int, marks: frozenset[int], k: int) -> tuple[int, bool]:
    wrapped = False
    while i in marks:
        i += 1
        if i == k:
            i, wrapped = 0, True
            break
    return i, wrapped


def degeneralize(aut: LDGBA) -> LDGBA:
    """An equivalent LDBA (one acceptance set); unchanged when K = 1."""
    k = aut.acceptance_sets
    if k == 1:
        return aut
    qi = aut.initial_component
    index: dict[tuple[int, int], int] = {}
    order: list[tuple[int, int]] = []

    def node(q: int, i: int) -> int:
        key = (q, 0 if q in qi else i)
        j = index.get(key)
        if j is None:
            j = index[key] = len(order)
            order.append(key)
        return j

    node(aut.initial, 0)
    edges: list[tuple[Edge, ...]] = []
    jumps: list[tuple[int, ...]] = []
    pos = 0
    while pos < len(order):
        q, i = order[pos]
        row = []
        for e in aut.edges[q]:
            if q in qi:
                row.append(Edge(e.guard, node(e.target, 0), frozenset()))
                continue
            i2, acc = _advance(i, e.marks, k)
            row.append(Edge(e.guard, node(e.target, i2), frozenset({0}) if acc else frozenset()))
        edges.append(tuple(row))
        jumps.append(tuple(node(t, 0) for t in aut.jumps(q)))
        pos += 1
    names = tuple(
        (aut.names[q] if q < len(aut.names) else str(q)) + ("" if q in qi else f" #{i}")
        for q, i in order
    )
    return LDGBA(
        aps=aut.aps,
        edges=tuple(edges),
        epsilon=tuple(jumps),
        acceptance_sets=1,
        initial=0,
        initial_component=frozenset(j for j, (q, _) in enumerate(order) if q in qi),
        names=names,
        formula=aut.formula,
    )
