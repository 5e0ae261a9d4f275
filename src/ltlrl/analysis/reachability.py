"""Maximum reachability probabilities of an EP-MDP, sound bounds and an optimal strategy.

``max_reachability(product, target)`` computes, for every state, the maximum over all
strategies of the probability to reach ``target`` (a bool mask over states):

1. Graph precomputation (compiled, :mod:`ltlrl.analysis.kernels`): states that cannot
   reach the target get 0 (Prob0E); states where some strategy reaches it almost surely
   (Prob1E, a greatest fixpoint) get 1.
2. Interval iteration on the remaining ("maybe") states: their maximal end components
   are collapsed (inside one the maximum is its best exit), so the Bellman operator has
   one fixpoint and lower bounds iterated from 0 and upper bounds iterated from 1 both
   converge to it; strongly connected components are solved in topological order with
   Gauss–Seidel sweeps until every state's gap (U − L) / max(L, L₀) is at most
   ``precision``, L₀ the initial states' lower bound
   (:func:`ltlrl.analysis.kernels.interval_iteration`), in rounds until the initial
   states' relative gap is. The bounds are sound whatever the number of sweeps;
   ``lower``/``upper`` hold them.
3. When there are at most :data:`~ltlrl.analysis.fastest.SOLVE_LIMIT` maybe states
   (``exact=None``), exact refinement by policy iteration: an initial *proper* strategy
   (every maybe state picks a value-maximising choice that strictly decreases a
   breadth-first distance to the value-1 states, falling back to any distance-decreasing
   choice) is evaluated by a sparse direct solve, then improved wherever a choice is
   better by more than ``improve_tol``; a strict improvement never creates an end
   component among the maybe states, so every strategy stays proper and every linear
   system is regular. The values then satisfy the Bellman optimality equation and equal
   the maximum, exact up to the solver's rounding (~1e-12). Without it the values are
   the midpoints of the bounds and the strategy is greedy on the lower bounds (within the
   bounds' width of optimal), made proper by breadth-first layers.

The strategy: maybe states keep the final policy-iteration choice (or the greedy one);
value-1 states use an attractor inside Prob1E (a choice whose successors all have value 1
and one of them is closer to the target); target states keep the choice given in
``target_strategy``; value-0 states take their first choice. The attractors follow most
likely paths, so the strategy does not rely on unlikely outcomes; with ``fast``
(default) both parts are then improved by a few policy-iteration rounds, among choices
that keep the values, towards the fewest expected steps (:mod:`ltlrl.analysis.fastest`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ltlrl.analysis import kernels
from ltlrl.analysis.fastest import SOLVE_LIMIT, fastest
from ltlrl.analysis.graph import (
    Entering,
    attractor,
    backward_reachable,
    choice_matrix,
    choice_owner,
    choices_inside,
    prob1_max,
    reverse_edges,
)
from ltlrl.memory import release
from ltlrl.product import EPMDP

if TYPE_CHECKING:
    from scipy.sparse import csr_matrix


@dataclass(eq=False)
class ReachResult:
    values: np.ndarray  # float64 per state
    strategy: np.ndarray  # global choice index per state
    zero: np.ndarray  # bool: value 0 by graph analysis
    one: np.ndarray  # bool: value 1 by graph analysis (Prob1E, target included)
    sweeps: float  # interval iteration: transitions visited / maybe states' transitions
    improvements: int  # policy-iteration rounds
    lower: np.ndarray  # sound lower bound per state
    upper: np.ndarray  # sound upper bound per state
    max_sweeps_in_scc: int = 0  # the most Gauss–Seidel sweeps one SCC took
    exact: bool = False  # values refined by policy iteration
    extrapolations: int = 0  # verified extrapolations of the interval iteration
    #: seconds per phase: "prob01" (graph precomputation), "mec_maybe" (MECs and SCCs of
    #: the maybe states), "vi" (interval iteration), "strategy" (refinement, strategy)
    phases: dict[str, float] = field(default_factory=dict)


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
    from scipy.sparse import identity
    from scipy.sparse.linalg import spsolve

    rows = P[strat[maybe_idx]]
    A = identity(len(maybe_idx), format="csc") - rows[:, maybe_idx].tocsc()
    b = np.asarray(rows[:, np.nonzero(one)[0]].sum(axis=1)).ravel()
    x = spsolve(A, b)
    return np.atleast_1d(x)


_NO_MARKS = np.zeros(0, dtype=np.int64)  # kernels.mec: every MEC (collapsed for the bounds)

#: Interval iteration's default relative precision (the width of the bounds is at most
#: this times the lower bound, hence at most this).
PRECISION = 1e-6
#: The precision of the value iteration that seeds an exact refinement.
_SEED_PRECISION = 1e-10


def _bounds(
    product: EPMDP,
    one: np.ndarray,
    maybe: np.ndarray,
    precision: float,
    max_sweeps: int,
    extrapolate_every: int = kernels.EXTRAPOLATE_EVERY,
) -> tuple[np.ndarray, np.ndarray, int, int, float, int]:
    """Sound (lower, upper) bounds of every state and the work done (see the module
    docstring, step 2): (lower, upper, transitions visited, largest sweeps in one SCC,
    seconds of the MEC decomposition of the maybe states, verified extrapolations)."""
    if not maybe.any():
        return np.where(one, 1.0, 0.0), np.where(one | maybe, 1.0, 0.0), 0, 0, 0.0, 0
    t0 = time.perf_counter()
    block, active, topo = kernels.mec(
        product.choice_ptr,
        product.trans_ptr,
        product.trans_next,
        np.ones(product.num_choices, dtype=bool),
        maybe,
        _NO_MARKS,
        0,
    )
    release()  # the decomposition's work arrays, before the sweeps' are made
    t_mec = time.perf_counter() - t0
    lower = np.where(one, 1.0, 0.0)
    upper = np.where(one | maybe, 1.0, 0.0)
    visited, worst, held = 0, 0, 0
    goal = precision
    # The first round asks for an absolute gap (scale 1); later ones measure each state's
    # gap against max(its lower bound, the initial states' lower bound), so that states
    # of tiny value are not resolved to a relative precision nobody asked for.
    scale = 1.0
    for _ in range(60):  # each round halves the goal; the bounds carry over
        v, w, h = kernels.interval_iteration(
            product.choice_ptr,
            product.trans_ptr,
            product.trans_next,
            product.trans_prob,
            one,
            maybe,
            block,
            active,
            topo,
            goal,
            max_sweeps,
            lower,
            upper,
            extrapolate_every,
            scale,
        )
        visited += v
        held += h
        worst = max(worst, w)
        lo = float(np.dot(product.init_probs, lower[product.init_states]))
        hi = float(np.dot(product.init_probs, upper[product.init_states]))
        if hi - lo <= precision * lo or w >= max_sweeps:
            break
        if scale > lo:
            scale = lo if lo > 0 else 0.5 * hi
        else:
            goal /= 2
    return lower, upper, visited, worst, t_mec, held


def max_reachability(
    product: EPMDP,
    target: np.ndarray,
    *,
    target_strategy: np.ndarray | None = None,
    precision: float = PRECISION,
    exact: bool | None = None,
    max_sweeps: int = 10_000_000,
    improve_tol: float = 1e-12,
    max_improvements: int = 1000,
    fast: bool = True,
    one_strategy: bool = True,
    strategy: bool = True,
    extrapolate_every: int = kernels.EXTRAPOLATE_EVERY,
) -> ReachResult:
    """Maximum probability to reach ``target`` from every state, sound bounds on it and a
    deterministic memoryless strategy, optimal or (without ``exact``) within the bounds'
    width of it (see the module docstring).

    ``precision``: relative width of the bounds at the initial states (every maybe
    state's width is within about precision × max(its lower bound, theirs)).
    ``exact``: refine by policy iteration (default: when the maybe states are at most
    :data:`~ltlrl.analysis.fastest.SOLVE_LIMIT`).
    ``fast``: among the optimal choices, reduce the expected number of steps until the
    value-1 region reaches the target and until the maybe region is left
    (:mod:`ltlrl.analysis.fastest`). ``one_strategy=False`` leaves the strategy of the
    value-1 states to the caller (they keep their first choice). ``strategy=False``: the
    values and bounds only (the values are the bounds' midpoints, no refinement, and
    every state keeps its first choice). ``extrapolate_every``: of
    :func:`~ltlrl.analysis.kernels.interval_iteration` (0: plain interval iteration).
    """
    want_strategy = strategy
    target = np.asarray(target, dtype=bool)
    if not want_strategy:
        exact = False
    t0 = time.perf_counter()
    rev: Entering | None = reverse_edges(product)
    can = backward_reachable(product, target, rev=rev)
    zero = ~can
    one = prob1_max(product, target, allowed=can, rev=rev)
    maybe = can & ~one
    n_maybe = int(maybe.sum())
    t1 = time.perf_counter()
    if exact is None:
        exact = n_maybe <= SOLVE_LIMIT
    if not (want_strategy and n_maybe and not exact):
        rev = None  # only the greedy strategy reads them again: not held through the bounds
    release()  # Prob0/Prob1E's work arrays (and the reverse edges)
    lower, upper, visited, worst, t_mec, held = _bounds(
        product,
        one,
        maybe,
        min(precision, _SEED_PRECISION) if exact else precision,
        max_sweeps,
        extrapolate_every,
    )
    t2 = time.perf_counter()
    # Every state's first choice, until a strategy is made.
    chosen = np.asarray(product.choice_ptr[:-1], dtype=np.int64).copy()
    if target_strategy is not None:
        chosen[target] = target_strategy[target]
    owner = choice_owner(product) if want_strategy else None
    values = np.where(one, 1.0, 0.0)
    P = (
        choice_matrix(product)
        if (n_maybe and exact) or (want_strategy and fast and one.sum() <= SOLVE_LIMIT)
        else None
    )
    if one_strategy and want_strategy:
        # Attractor towards the target inside Prob1E, then made fast.
        inside_one = choices_inside(product, one)
        _, chosen = attractor(product, target, inside_one, chosen)
        if fast:
            chosen = fastest(product, one & ~target, inside_one, chosen, P=P)
    improvements = 0
    if n_maybe and not exact:
        values = np.where(maybe, 0.5 * (lower + upper), values)
        if want_strategy:
            assert owner is not None and rev is not None  # kept for the greedy strategy
            chosen = _greedy_proper(product, lower, one, maybe, owner, chosen, rev)
    elif n_maybe:
        assert owner is not None  # an exact refinement makes a strategy
        maybe_idx = np.nonzero(maybe)[0]
        mchoices = np.nonzero(maybe[owner])[0]
        assert P is not None  # built whenever there is an exact refinement
        Pm = P[mchoices]
        starts = np.searchsorted(owner[mchoices], maybe_idx)
        lengths = np.diff(np.append(starts, len(mchoices)))
        v = lower.copy()
        # Initial proper chosen: value-maximising, distance-decreasing choices.
        q = Pm @ v
        best, _ = _segment_best(q, starts)
        good = np.zeros(product.num_choices, dtype=bool)
        good[mchoices] = q >= np.repeat(best, lengths) - 1e-9
        reached, strat = attractor(product, one, good, chosen)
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
        chosen = strat
    np.clip(values, 0.0, 1.0, out=values)
    values[one] = 1.0
    values[zero] = 0.0
    lower = np.minimum(lower, values)  # the solver's rounding, never beyond ~1e-12
    upper = np.maximum(upper, values)
    return ReachResult(
        values=values,
        strategy=chosen,
        zero=zero,
        one=one,
        sweeps=visited / max(1, _transitions_of(product, maybe)),
        improvements=improvements,
        lower=lower,
        upper=upper,
        max_sweeps_in_scc=worst,
        exact=bool(exact),
        extrapolations=held,
        phases={
            "prob01": t1 - t0,
            "mec_maybe": t_mec,
            "vi": t2 - t1 - t_mec,
            "strategy": time.perf_counter() - t2,
        },
    )


def _transitions_of(product: EPMDP, states: np.ndarray) -> int:
    """The number of transitions of the choices of ``states`` (a bool mask)."""
    per_state = np.diff(product.trans_ptr[product.choice_ptr])
    return int(per_state[states].sum())


def _greedy_proper(
    product: EPMDP,
    lower: np.ndarray,
    one: np.ndarray,
    maybe: np.ndarray,
    owner: np.ndarray,
    strategy: np.ndarray,
    rev: Entering,
) -> np.ndarray:
    """Maybe states: a choice maximising the lower bounds' Q-value (to 1e-9), made proper
    by breadth-first layers towards the value-1 states (then towards any reached state)."""
    q = kernels.choice_values(product.trans_ptr, product.trans_next, product.trans_prob, lower)
    best = np.full(product.num_states, -1.0)
    np.maximum.at(best, owner, q)
    good = maybe[owner] & (q >= best[owner] - 1e-9)
    strat = strategy.copy()
    reached = kernels.attract(product.choice_ptr, *rev, one, good, strat)
    if not reached[maybe].all():
        kernels.attract(product.choice_ptr, *rev, reached, maybe[owner] & ~reached[owner], strat)
    return strat


def max_reach_values(product: EPMDP, target: np.ndarray, **kw: Any) -> np.ndarray:
    """Just the values of :func:`max_reachability`."""
    return max_reachability(product, target, **kw).values


__all__ = ["ReachResult", "max_reachability", "max_reach_values"]
