"""Maximum reachability probabilities of an EP-MDP and an optimal memoryless strategy.

``max_reachability(product, target)`` computes, for every state, the maximum over all
strategies of the probability to reach ``target`` (a bool mask over states):

1. Graph precomputation: states that cannot reach the target get 0; states where some
   strategy reaches it almost surely (Prob1E, a greatest fixpoint) get 1.
2. Value iteration from below on the remaining states ("maybe" states) until the
   sup-norm of an update is below ``tol`` (or ``max_sweeps`` sweeps).
3. Exact refinement by policy iteration: an initial *proper* strategy (every maybe state
   picks a value-maximising choice that strictly decreases a breadth-first distance to
   the value-1 states, falling back to any distance-decreasing choice) is evaluated by a
   sparse direct solve, then improved wherever a choice is better by more than
   ``improve_tol``; a strict improvement never creates an end component among the maybe
   states, so every strategy stays proper and every linear system is regular. At the end
   the values satisfy the Bellman optimality equation and equal the maximum (they are
   the value of a strategy, hence at most the least fixpoint, and a fixpoint, hence at
   least it), exact up to the solver's rounding (~1e-12).

The strategy: maybe states keep the final policy-iteration choice; value-1 states use an
attractor inside Prob1E (a choice whose successors all have value 1 and one of them is
closer to the target); target states keep the choice given in ``target_strategy``;
value-0 states take their first choice. The attractors follow most likely paths, so the
strategy does not rely on unlikely outcomes; with ``fast`` (default) both parts are then
improved by a few policy-iteration rounds, among choices that keep the values, towards
the fewest expected steps (:mod:`ltlrl.analysis.fastest`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix, identity
from scipy.sparse.linalg import spsolve

from ltlrl.analysis.fastest import fastest
from ltlrl.analysis.graph import (
    attractor,
    backward_reachable,
    choice_matrix,
    choice_owner,
    choices_inside,
    prob1_max,
)
from ltlrl.product import EPMDP


@dataclass(eq=False)
class ReachResult:
    values: np.ndarray  # float64 per state
    strategy: np.ndarray  # global choice index per state
    zero: np.ndarray  # bool: value 0 by graph analysis
    one: np.ndarray  # bool: value 1 by graph analysis (Prob1E, target included)
    sweeps: int  # value-iteration sweeps
    improvements: int  # policy-iteration rounds


def _segment_best(q: np.ndarray, starts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per segment (segments start at ``starts`` and cover q): max and the position of
    its first occurrence."""
    best = np.maximum.reduceat(q, starts)
    lengths = np.diff(np.append(starts, len(q)))
    rep = np.repeat(best, lengths)
    pos = np.where(q >= rep, np.arange(len(q)), len(q))
    return best, np.minimum.reduceat(pos, starts)


def _solve_policy(
    P: csr_matrix, strat: np.ndarray, maybe_idx: np.ndarray, one: np.ndarray
) -> np.ndarray:
    """Reachability values of the maybe states under a proper strategy."""
    rows = P[strat[maybe_idx]]
    A = identity(len(maybe_idx), format="csc") - rows[:, maybe_idx].tocsc()
    b = np.asarray(rows[:, np.nonzero(one)[0]].sum(axis=1)).ravel()
    x = spsolve(A, b)
    return np.atleast_1d(x)


def max_reachability(
    product: EPMDP,
    target: np.ndarray,
    *,
    target_strategy: np.ndarray | None = None,
    tol: float = 1e-10,
    max_sweeps: int = 100_000,
    improve_tol: float = 1e-12,
    max_improvements: int = 1000,
    fast: bool = True,
    one_strategy: bool = True,
) -> ReachResult:
    """Maximum probability to reach ``target`` from every state, and an optimal
    deterministic memoryless strategy (see the module docstring).

    ``fast``: among the optimal choices, reduce the expected number of steps until the
    value-1 region reaches the target and until the maybe region is left
    (:mod:`ltlrl.analysis.fastest`). ``one_strategy=False`` leaves the strategy of the
    value-1 states to the caller (they keep their first choice).
    """
    target = np.asarray(target, dtype=bool)
    owner = choice_owner(product)
    base = np.asarray(product.choice_ptr[:-1], dtype=np.int64)
    strategy = base.copy()
    if target_strategy is not None:
        strategy[target] = target_strategy[target]
    can = backward_reachable(product, target)
    zero = ~can
    one = prob1_max(product, target, allowed=can)
    maybe = can & ~one
    values = np.where(one, 1.0, 0.0)
    P = choice_matrix(product) if (maybe.any() or fast) else None
    if one_strategy:
        # Attractor towards the target inside Prob1E, then made fast.
        inside_one = choices_inside(product, one)
        _, strategy = attractor(product, target, inside_one, strategy)
        if fast:
            strategy = fastest(product, one & ~target, inside_one, strategy, P=P)
    sweeps = improvements = 0
    if maybe.any():
        maybe_idx = np.nonzero(maybe)[0]
        mchoices = np.nonzero(maybe[owner])[0]
        Pm = P[mchoices]
        starts = np.searchsorted(owner[mchoices], maybe_idx)
        lengths = np.diff(np.append(starts, len(mchoices)))
        # 2. Value iteration from below.
        v = values.copy()
        while sweeps < max_sweeps:
            sweeps += 1
            new = np.maximum.reduceat(Pm @ v, starts)
            delta = np.max(np.abs(new - v[maybe_idx]))
            v[maybe_idx] = new
            if delta < tol:
                break
        # 3. Initial proper strategy: value-maximising, distance-decreasing choices.
        q = Pm @ v
        best, _ = _segment_best(q, starts)
        slack = max(100 * tol, 1e-9)
        good = np.zeros(product.num_choices, dtype=bool)
        good[mchoices] = q >= np.repeat(best, lengths) - slack
        reached, strat = attractor(product, one, good, strategy)
        if not reached[maybe].all():
            allm = np.zeros(product.num_choices, dtype=bool)
            allm[mchoices] = True
            allm &= ~reached[owner]
            _, strat = attractor(product, reached, allm, strat)
        # Policy iteration.
        while True:
            v[maybe_idx] = _solve_policy(P, strat, maybe_idx, one)
            q = Pm @ v
            best, arg = _segment_best(q, starts)
            better = best > v[maybe_idx] + improve_tol * np.maximum(1.0, v[maybe_idx])
            if not better.any() or improvements >= max_improvements:
                break
            improvements += 1
            strat[maybe_idx[better]] = mchoices[arg[better]]
        if fast:
            opt = np.zeros(product.num_choices, dtype=bool)
            opt[mchoices] = q >= np.repeat(v[maybe_idx], lengths) - 1e-11
            strat = fastest(product, maybe, opt, strat, P=P)
        values = v
        strategy = strat
        np.clip(values, 0.0, 1.0, out=values)
        values[one] = 1.0
        values[zero] = 0.0
    return ReachResult(
        values=values,
        strategy=strategy,
        zero=zero,
        one=one,
        sweeps=sweeps,
        improvements=improvements,
    )


def max_reach_values(product: EPMDP, target: np.ndarray, **kw) -> np.ndarray:
    """Just the values of :func:`max_reachability`."""
    return max_reachability(product, target, **kw).values


__all__ = ["ReachResult", "max_reachability", "max_reach_values"]
