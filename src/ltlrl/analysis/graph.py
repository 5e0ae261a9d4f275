"""Graph helpers over an EP-MDP's CSR arrays: sparse matrices, reachability, attractors.

Everything here works on whole arrays (scipy.sparse / scipy.sparse.csgraph); there is no
recursion and no Python loop over states. A *choice mask* is a bool array over the
product's choices selecting the choices a computation may use.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order, dijkstra

from ltlrl.product import EPMDP


def choice_owner(product: EPMDP) -> np.ndarray:
    """The product state owning each choice (int64)."""
    return np.repeat(np.arange(product.num_states, dtype=np.int64), np.diff(product.choice_ptr))


def transition_owner(product: EPMDP) -> np.ndarray:
    """The choice owning each transition (int64)."""
    return np.repeat(np.arange(product.num_choices, dtype=np.int64), np.diff(product.trans_ptr))


def choice_matrix(product: EPMDP) -> csr_matrix:
    """The C × n matrix of successor probabilities: row c is the distribution of choice c.

    Duplicate (choice, successor) entries, if any, are summed.
    """
    C, n = product.num_choices, product.num_states
    # Copies: sum_duplicates sorts in place and must not touch the product's arrays.
    m = csr_matrix(
        (product.trans_prob.copy(), product.trans_next.astype(np.int64), product.trans_ptr.copy()),
        shape=(C, n),
    )
    m.sum_duplicates()
    return m


def choices_inside(
    product: EPMDP, allowed_states: np.ndarray, choice_mask: np.ndarray | None = None
) -> np.ndarray:
    """Choices (optionally among ``choice_mask``) owned by an allowed state whose every
    successor is an allowed state."""
    tc = transition_owner(product)
    bad = np.zeros(product.num_choices, dtype=bool)
    bad[tc[~allowed_states[product.trans_next]]] = True
    ok = allowed_states[choice_owner(product)] & ~bad
    if choice_mask is not None:
        ok &= choice_mask
    return ok


def _bipartite_reverse(
    product: EPMDP,
    choice_mask: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Edges (sources, destinations) of the reverse bipartite graph, and the root's index.

    Nodes 0..n-1 are states, n..n+C-1 choices, n+C a virtual root (its edges to the
    targets are added by :func:`_search`). Edges: successor state → choice (for allowed
    choices), allowed choice → owner state.
    """
    n, C = product.num_states, product.num_choices
    tc = transition_owner(product)
    keep = choice_mask[tc]
    src1 = product.trans_next[keep].astype(np.int64)
    dst1 = n + tc[keep]
    allowed = np.nonzero(choice_mask)[0]
    src2 = n + allowed
    dst2 = choice_owner(product)[allowed]
    return np.concatenate([src1, src2]), np.concatenate([dst1, dst2]), n + C


def _search(product: EPMDP, target: np.ndarray, choice_mask: np.ndarray):
    """BFS from ``target`` states backwards through allowed choices.

    Returns (order, predecessors) of scipy's breadth_first_order over the reverse
    bipartite graph, rooted at a virtual node whose children are the target states.
    """
    src, dst, root = _bipartite_reverse(product, choice_mask)
    t = np.nonzero(target)[0]
    src = np.concatenate([src, np.full(len(t), root, dtype=np.int64)])
    dst = np.concatenate([dst, t.astype(np.int64)])
    g = csr_matrix((np.ones(len(src), dtype=np.int8), (src, dst)), shape=(root + 1, root + 1))
    return breadth_first_order(g, root, directed=True, return_predecessors=True)


def backward_reachable(
    product: EPMDP, target: np.ndarray, choice_mask: np.ndarray | None = None
) -> np.ndarray:
    """States from which some path through allowed choices reaches ``target`` (bool mask,
    target states included)."""
    n = product.num_states
    if choice_mask is None:
        choice_mask = np.ones(product.num_choices, dtype=bool)
    order, _ = _search(product, target, choice_mask)
    out = np.zeros(n, dtype=bool)
    out[order[order < n]] = True
    return out


_STEP = 1e-6  # per-edge cost added to -log p (a tie-break towards fewer steps)


def attractor(
    product: EPMDP, target: np.ndarray, choice_mask: np.ndarray, strategy: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Positive-probability attractor of ``target`` through allowed choices.

    Returns (reached, strategy): ``reached`` marks the states from which a path of
    allowed choices reaches ``target``; every reached non-target state gets in
    ``strategy`` (a copy of the given array, or a fresh one filled with -1) the first
    choice of a *most likely* such path (Dijkstra over -log p, ties broken towards fewer
    steps), so that a grid robot takes the intended move rather than relying on a slip.
    The chosen choices form a tree towards the target, so a memoryless policy following
    them inside a region it cannot leave reaches the target almost surely.
    """
    n, C = product.num_states, product.num_choices
    P = choice_matrix(product).tocoo()
    keep = choice_mask[P.row] & (P.data > 0)
    rows, cols, p = P.row[keep].astype(np.int64), P.col[keep].astype(np.int64), P.data[keep]
    allowed = np.nonzero(choice_mask)[0]
    root = n + C
    t = np.nonzero(target)[0]
    # Edge weights must be positive (csgraph drops explicit zeros): a small step cost.
    src = np.concatenate([cols, n + allowed, np.full(len(t), root, dtype=np.int64)])
    dst = np.concatenate([n + rows, choice_owner(product)[allowed], t.astype(np.int64)])
    w = np.concatenate(
        [np.maximum(-np.log(p), 0.0) + _STEP, np.full(len(allowed), _STEP), np.full(len(t), _STEP)]
    )
    g = csr_matrix((w, (src, dst)), shape=(root + 1, root + 1))
    dist, pred = dijkstra(g, directed=True, indices=root, return_predecessors=True)
    reached = np.isfinite(dist[:n])
    strat = np.full(n, -1, dtype=np.int64) if strategy is None else strategy.copy()
    inner = np.nonzero(reached & ~target)[0]
    strat[inner] = pred[inner] - n  # the choice node on the shortest path
    return reached, strat


def prob1_max(
    product: EPMDP,
    target: np.ndarray,
    allowed: np.ndarray | None = None,
) -> np.ndarray:
    """States where some strategy reaches ``target`` with probability 1 (Prob1E).

    Greatest fixpoint: U ← states that reach the target using only choices whose every
    successor stays in U; repeat until U is stable. ``allowed`` restricts U from the
    start (default: all states).
    """
    U = np.ones(product.num_states, dtype=bool) if allowed is None else allowed.copy()
    U |= target
    while True:
        ok = choices_inside(product, U)
        R = backward_reachable(product, target, ok) & U
        if (R == U).all():
            return U
        U = R
