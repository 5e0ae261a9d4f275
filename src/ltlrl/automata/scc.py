"""Strongly connected components and backward reachability of the small graphs the
automata layer builds.

Plain Python (iterative Tarjan), so that translating a formula imports neither scipy
nor numpy: ``ltlrl translate`` starts in a fraction of a second.
"""

from __future__ import annotations

from collections.abc import Sequence


def strong_components(n: int, rows: Sequence[int], cols: Sequence[int]) -> list[int]:
    """The component of each of the ``n`` nodes of the graph with edges
    ``rows[i] -> cols[i]``, as labels 0..k-1 (two nodes share a label iff each reaches
    the other), like ``scipy.sparse.csgraph.connected_components(..., "strong")``."""
    succ: list[list[int]] = [[] for _ in range(n)]
    for r, c in zip(rows, cols):
        succ[int(r)].append(int(c))
    index = [-1] * n
    low = [0] * n
    on_stack = [False] * n
    labels = [-1] * n
    stack: list[int] = []
    counter = 0
    found = 0
    for root in range(n):
        if index[root] >= 0:
            continue
        work = [(root, 0)]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack[root] = True
        while work:
            v, i = work[-1]
            if i < len(succ[v]):
                work[-1] = (v, i + 1)
                w = succ[v][i]
                if index[w] < 0:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack[w] = True
                    work.append((w, 0))
                elif on_stack[w] and index[w] < low[v]:
                    low[v] = index[w]
                continue
            work.pop()
            if work:
                u = work[-1][0]
                if low[v] < low[u]:
                    low[u] = low[v]
            if low[v] == index[v]:  # v roots a component: pop it
                while True:
                    w = stack.pop()
                    on_stack[w] = False
                    labels[w] = found
                    if w == v:
                        break
                found += 1
    return labels


def backward_reachable(
    n: int, rows: Sequence[int], cols: Sequence[int], seeds: Sequence[bool]
) -> list[bool]:
    """Which of the ``n`` nodes reach a seed (``seeds[v]`` true) along the edges
    ``rows[i] -> cols[i]``; seeds reach themselves."""
    preds: list[list[int]] = [[] for _ in range(n)]
    for r, c in zip(rows, cols):
        preds[int(c)].append(int(r))
    found = [bool(x) for x in seeds]
    stack = [v for v in range(n) if found[v]]
    while stack:
        t = stack.pop()
        for s in preds[t]:
            if not found[s]:
                found[s] = True
                stack.append(s)
    return found
