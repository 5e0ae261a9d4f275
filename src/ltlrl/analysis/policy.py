"""Exact satisfaction probability of a memoryless deterministic policy on an EP-MDP.

A policy is an integer array over product states holding a *global* choice index
(``product.choice_ptr[x] <= policy[x] < product.choice_ptr[x+1]``), e.g. ``strategy`` of
:class:`~ltlrl.analysis.pmax.PmaxResult`; :func:`policy_from_local` converts per-state
offsets (``argmax`` over a Q-table row) to that form. Entries of states the policy never
visits from x0 are not read (they may be -1).

The policy induces a Markov chain; from x0 it ends up almost surely in a bottom SCC
(BSCC), where it takes every transition infinitely often. A BSCC is *accepting* iff the
marks of the chosen choices of its states cover all K acceptance sets; the probability
that the policy satisfies the task is the probability to reach an accepting BSCC,
obtained by one sparse linear solve over the transient states that can reach one.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from ltlrl.analysis.tasks import Task, task_product
from ltlrl.csr import row_ranges
from ltlrl.models.plmdp import PLMDP
from ltlrl.product import EPMDP

if TYPE_CHECKING:
    from scipy.sparse import csr_matrix


def policy_from_local(product: EPMDP, local: np.ndarray) -> np.ndarray:
    """Global choice indices from per-state offsets into each state's choices."""
    local = np.asarray(local, dtype=np.int64)
    if len(local) != product.num_states:
        raise ValueError(f"a policy needs one entry per product state ({product.num_states})")
    width = np.diff(product.choice_ptr)
    if ((local < 0) | (local >= width)).any():
        raise ValueError("a local choice offset lies outside its state's choices")
    policy: np.ndarray = product.choice_ptr[:-1] + local
    return policy


def _valid(product: EPMDP, policy: np.ndarray) -> np.ndarray:
    return (policy >= product.choice_ptr[:-1]) & (policy < product.choice_ptr[1:])


def induced_chain(
    product: EPMDP, policy: np.ndarray, starts: np.ndarray | None = None
) -> tuple[np.ndarray, csr_matrix]:
    """The states visited from x0 (or from the product states ``starts``) under
    ``policy`` (sorted) and the induced transition matrix among them. Raises ValueError
    if a visited state's entry is not one of its choices."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import breadth_first_order

    n = product.num_states
    policy = np.asarray(policy, dtype=np.int64)
    if policy.shape != (n,):
        raise ValueError(f"a policy needs one entry per product state ({n})")
    valid = _valid(product, policy)
    c = np.where(valid, policy, 0)
    counts = np.where(valid, product.trans_ptr[c + 1] - product.trans_ptr[c], 0)
    ptr = np.zeros(n + 2, dtype=np.int64)  # one extra row: a root linked to x0
    ptr[1 : n + 1] = np.cumsum(counts)
    total = int(ptr[n])
    offset = np.repeat(product.trans_ptr[c] - ptr[:n], counts)
    idx = offset + np.arange(total)
    roots = product.init_states if starts is None else np.asarray(starts, dtype=np.int64)
    cols = np.concatenate([product.trans_next[idx].astype(np.int64), roots])
    data = np.concatenate([product.trans_prob[idx], np.ones(len(roots))])
    ptr[n + 1] = total + len(roots)
    g = csr_matrix((data, cols, ptr), shape=(n + 1, n + 1))
    order = breadth_first_order(g, n, directed=True, return_predecessors=False)
    visited = np.sort(order[order < n])
    bad = visited[~valid[visited]]
    if len(bad):
        raise ValueError(
            f"policy entry of product state {int(bad[0])} ({policy[bad[0]]}) "
            "is not one of its choices"
        )
    M = g[:n][visited][:, visited]
    M.sum_duplicates()
    return visited, M.tocsr()


def policy_mdp_choices(product: EPMDP, policy: np.ndarray) -> np.ndarray:
    """The MDP choices (indices into ``product.model``'s choices, sorted, distinct) that
    ``policy`` takes at the product states it visits from x0: what a learner must have
    sampled to vouch for the policy."""
    visited, _ = induced_chain(product, policy)
    c = np.asarray(policy, dtype=np.int64)[visited]
    mdp = product.choice_action[c] >= 0  # not an ε-jump, not the sink's loop
    x, c = visited[mdp], c[mdp]
    # a state's MDP choices come first among its product choices, in the model's order
    local = c - product.choice_ptr[x]
    out: np.ndarray = np.unique(product.model.choice_ptr[product.state_s[x]] + local)
    return out


def policy_state_probabilities(
    product: EPMDP, policy: np.ndarray, starts: np.ndarray | None = None
) -> np.ndarray:
    """Per product state, the probability that ``policy`` satisfies the task from it,
    for the states visited from x0 (or from the product states ``starts``; NaN
    elsewhere)."""
    from scipy.sparse.csgraph import connected_components

    policy = np.asarray(policy, dtype=np.int64)
    visited, M = induced_chain(product, policy, starts)
    m = len(visited)
    _, scc = connected_components(M, directed=True, connection="strong")
    coo = M.tocoo()
    leaves = scc[coo.row] != scc[coo.col]
    ncomp = int(scc.max()) + 1 if m else 0
    bottom = np.ones(ncomp, dtype=bool)
    bottom[scc[coo.row[leaves]]] = False
    marks = np.zeros(ncomp, dtype=np.int64)
    np.bitwise_or.at(marks, scc, product.choice_marks[policy[visited]])
    full = (1 << product.acceptance_sets) - 1
    good_comp = bottom & ((marks & full) == full)
    good = good_comp[scc]
    out = np.full(product.num_states, np.nan)
    out[visited] = _chain_reach(M, good)
    return out


def _reaching(rev: csr_matrix, sources: np.ndarray) -> np.ndarray:
    """The states of a chain with a path to one of ``sources`` (bool), from its reverse
    ``rev`` (a backward search from a root joined to every source)."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import breadth_first_order

    m = rev.shape[0]
    si = np.nonzero(sources)[0]
    rg = csr_matrix(
        (
            np.concatenate([rev.data, np.ones(len(si))]),
            np.concatenate([rev.indices, si]),
            np.append(rev.indptr, rev.indptr[-1] + len(si)),
        ),
        shape=(m + 1, m + 1),
    )
    order = breadth_first_order(rg, m, directed=True, return_predecessors=False)
    out = np.zeros(m, dtype=bool)
    out[order[order < m]] = True
    return out


def _chain_reach(M: csr_matrix, good: np.ndarray) -> np.ndarray:
    """Probability to reach a ``good`` state from every state of the chain ``M``: zero
    where no good state is reachable, one where no such zero state is before a good one
    (both by backward search, so exact), one sparse solve for the rest (a solve alone
    left 4e-9 below one where the answer is one: a suite policy scored 0.9999999958)."""
    from scipy.sparse import diags, identity
    from scipy.sparse.linalg import spsolve

    rev = (diags((~good).astype(np.float64)) @ M).T.tocsr()  # (paths end at good states)
    can = _reaching(rev, good)
    certain = good | (can & ~_reaching(rev, ~can))
    val = np.where(certain, 1.0, 0.0)
    trans = np.nonzero(can & ~certain)[0]
    if len(trans):
        rows = M[trans]
        A = identity(len(trans), format="csc") - rows[:, trans].tocsc()
        b = np.asarray(rows[:, np.nonzero(certain)[0]].sum(axis=1)).ravel()
        val[trans] = np.clip(np.atleast_1d(spsolve(A, b)), 0.0, 1.0)
    return val


def policy_reach_probability(
    product: EPMDP, policy: np.ndarray, targets: np.ndarray | Sequence[int]
) -> float:
    """Exact probability that ``policy`` ever reaches one of the product states
    ``targets`` (indices or a boolean mask) from x0; e.g. ``[product.sink]``: the
    probability that the run violates the task at a finite point."""
    policy = np.asarray(policy, dtype=np.int64)
    visited, M = induced_chain(product, policy)
    mask = np.zeros(product.num_states, dtype=bool)
    t = np.asarray(targets)
    if t.dtype == bool:
        mask |= t
    else:
        mask[t[t >= 0].astype(np.int64)] = True
    val = _chain_reach(M, mask[visited])
    pos = np.searchsorted(visited, product.init_states)
    return float(np.clip(np.dot(product.init_probs, val[pos]), 0.0, 1.0))


def policy_visit_probability(
    product: EPMDP, policy: np.ndarray, mdp_states: Iterable[int]
) -> float:
    """Exact probability that ``policy`` ever brings the MDP into one of ``mdp_states``
    (indices) from x0, e.g. that a robot ever enters a corridor it should avoid."""
    mask = np.isin(product.state_s, np.asarray(list(mdp_states), dtype=np.int64))
    return policy_reach_probability(product, policy, mask & (product.state_s >= 0))


def policy_flow(product: EPMDP, policy: np.ndarray, steps: int) -> np.ndarray:
    """Expected number of MDP moves s → s' that ``policy`` makes in its first ``steps``
    steps from x0 (ε-jumps count as steps, as in a learning episode, but not as moves;
    after the sink nothing moves): an (n, n) array over MDP states."""
    policy = np.asarray(policy, dtype=np.int64)
    n = product.model.num_states
    visited, _ = induced_chain(product, policy)
    c = policy[visited]
    counts = product.trans_ptr[c + 1] - product.trans_ptr[c]
    owner, idx = row_ranges(product.trans_ptr, c)
    src = visited[owner]
    dst = product.trans_next[idx].astype(np.int64)
    prob = product.trans_prob[idx]
    move = np.repeat(product.choice_action[c] >= 0, counts) & (dst != product.sink)
    pair = product.state_s[src].astype(np.int64) * n + np.where(
        dst == product.sink, 0, product.state_s[np.maximum(dst, 0)]
    ).astype(np.int64)
    d: np.ndarray = np.zeros(product.num_states)
    np.add.at(d, product.init_states, product.init_probs)
    flow = np.zeros(n * n)
    for _ in range(int(steps)):
        w = d[src] * prob
        flow += np.bincount(pair[move], weights=w[move], minlength=n * n)
        d = np.bincount(dst, weights=w, minlength=product.num_states)
        if product.sink >= 0:
            d[product.sink] = 0.0
    return flow.reshape(n, n)


def policy_probability_product(product: EPMDP, policy: np.ndarray) -> float:
    """Exact probability that the memoryless deterministic ``policy`` (global choice
    indices per product state) satisfies the task from x0."""
    vals = policy_state_probabilities(product, policy)
    return float(np.clip(np.dot(product.init_probs, vals[product.init_states]), 0.0, 1.0))


def policy_probability(
    model: PLMDP, task: Task, policy: np.ndarray, *, frontier: bool = True
) -> float:
    """:func:`policy_probability_product` on ``build_product(model, translate(task),
    frontier=frontier)``; ``policy`` indexes that product's choices (the construction is
    deterministic, so a policy computed on an equal build applies)."""
    return policy_probability_product(task_product(model, task, frontier=frontier), policy)
