"""The automata layer's own strongly connected components agree with scipy's."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from ltlrl.automata.scc import strong_components


@st.composite
def graphs(draw):
    n = draw(st.integers(1, 30))
    edges = draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)), max_size=4 * n))
    return n, [a for a, _ in edges], [b for _, b in edges]


def same_partition(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return all(len(set(b[a == x])) == 1 for x in set(a)) and len(set(a)) == len(set(b))


@settings(max_examples=300, deadline=None)
@given(graphs())
def test_components_are_scipys(graph):
    n, rows, cols = graph
    labels = strong_components(n, rows, cols)
    g = csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
    k, expected = connected_components(g, directed=True, connection="strong")
    assert sorted(set(labels)) == list(range(k))
    assert same_partition(labels, expected)


def test_a_cycle_and_a_tail():
    # 0 -> 1 -> 2 -> 1, 3 alone: {0}, {1, 2}, {3}
    labels = strong_components(4, [0, 1, 2], [1, 2, 1])
    assert labels[1] == labels[2] and len({labels[0], labels[1], labels[3]}) == 3


def test_a_long_path_needs_no_recursion():
    n = 50_000
    labels = strong_components(n, list(range(n - 1)), list(range(1, n)))
    assert len(set(labels)) == n
