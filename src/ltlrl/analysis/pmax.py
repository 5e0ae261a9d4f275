"""Exact maximum satisfaction probability (Pmax) of an LTL task and an optimal strategy.

On the EP-MDP the task holds on a run iff the run's accepting steps satisfy the
generalized Büchi condition; the maximum probability of that is the maximum
probability to reach the union of the accepting maximal end components (an accepting
MEC can be stayed in forever while using every internal choice infinitely often). So
Pmax = max reachability of the accepting-MEC states (:mod:`ltlrl.analysis.reachability`),
evaluated at the initial distribution x0.

The strategy is deterministic and memoryless over product states:

* value-1 states head for the *goal* choices: the internal accepting choices
  (``choice_accepting``) of the accepting MECs (for a plain product's accepting MEC
  without one, its internal choices carrying some mark). A state owning a goal choice
  takes it; other states of an accepting MEC use internal choices only; the other
  value-1 states use only choices whose successors all have value 1. Among those, each
  state takes the first choice of a most likely path to a goal state (an attractor, so
  goal choices are taken infinitely often almost surely), polished towards the fewest
  expected steps. On a frontier product (E-LDGBA) accepting steps infinitely often imply
  every acceptance set infinitely often, so the induced chain satisfies the task almost
  surely there; on a plain product (``frontier=False``) a memoryless strategy may be
  unable to do so (the paper's Example 1), so there the strategy is optimal only when
  K = 1;
* states with a value strictly between 0 and 1 take reachability-optimal choices that
  leave that region almost surely (:mod:`ltlrl.analysis.reachability`); value-0 states
  their first choice.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from ltlrl.analysis.fastest import fastest
from ltlrl.analysis.graph import attractor, choice_owner, choices_inside
from ltlrl.analysis.mec import MECDecomposition, mec_decomposition
from ltlrl.analysis.reachability import PRECISION, ReachResult, max_reachability
from ltlrl.analysis.tasks import Task, task_automaton
from ltlrl.memory import release
from ltlrl.models.plmdp import PLMDP
from ltlrl.product import EPMDP, build_product


@dataclass(eq=False)
class PmaxResult:
    """Result of :func:`max_probability_product`.

    ``pmax`` = Σ init_probs · values[init_states]; ``values[x]`` the maximum
    satisfaction probability from product state x; ``strategy[x]`` an optimal global
    choice index of x (None when not asked for); ``accepting_mec_states`` a bool mask
    over product states; ``mec_count`` the number of accepting MECs (``mecs`` holds
    them: the MECs that are not accepting are not computed).
    ``pmax_lower`` <= Pmax <= ``pmax_upper`` are sound bounds (interval iteration), of
    relative width at most the precision asked for.
    """

    pmax: float
    pmax_lower: float
    pmax_upper: float
    values: np.ndarray
    strategy: np.ndarray | None
    product: EPMDP
    mec_count: int
    accepting_mec_states: np.ndarray
    seconds: float
    mecs: MECDecomposition | None = dataclasses.field(repr=False, default=None)
    #: seconds per phase: "mec" and those of :attr:`ReachResult.phases`
    phases: dict[str, float] = dataclasses.field(default_factory=dict)
    reach: ReachResult | None = dataclasses.field(repr=False, default=None)

    def per_mdp_state(self) -> np.ndarray:
        """Pmax when starting in each MDP state s, as far as this product knows it.

        Starting in s means the initial label is drawn from p_L(s, ·), the automaton is
        in its initial state q0 and the frontier is full (0 for a plain product), so the
        value is Σ_l p_L(s, l) · values[(s, l, q0, T0)]. It is NaN when some of these
        product states were not reached from this product's x0; then use
        :func:`max_probability_each_state`. For the model's initial state this equals
        ``pmax`` unless the model fixes ``initial_label``.
        """
        return _per_mdp_state(self.product, self.values)

    def summary(self) -> dict[str, float | int]:
        p = self.product
        return {
            "pmax": self.pmax,
            "pmax_lower": self.pmax_lower,
            "pmax_upper": self.pmax_upper,
            "product_states": p.num_states,
            "automaton_states": p.automaton.num_states,
            "acceptance_sets": p.acceptance_sets,
            "mec_count": self.mec_count,
            "seconds": self.seconds,
        }


def _per_mdp_state(product: EPMDP, values: np.ndarray) -> np.ndarray:
    model = product.model
    T0 = (1 << product.acceptance_sets) - 1 if product.frontier else 0
    fresh = np.nonzero(
        (product.state_s >= 0)
        & (product.state_q == product.automaton.initial)
        & (product.state_T == T0)
    )[0]
    where = {
        (int(s), int(lab)): int(x)
        for x, s, lab in zip(fresh, product.state_s[fresh], product.state_label[fresh])
    }
    out = np.full(model.num_states, np.nan)
    for s in range(model.num_states):
        labs, probs = model.labels(s)
        total = 0.0
        for lab, p in zip(labs.tolist(), probs.tolist()):
            x = where.get((s, lab))
            if x is None:
                break
            total += p * values[x]
        else:
            out[s] = total
    return out


def _goal_choices(product: EPMDP, mecs: MECDecomposition) -> np.ndarray:
    """Internal choices of accepting MECs that the strategy heads for: the accepting
    ones (``choice_accepting``), or in an accepting MEC without any (plain products only)
    those carrying some mark."""
    acc_choice = mecs.accepting_choices()
    if mecs.count == 0:
        return acc_choice
    cmec = mecs.choice_mec
    has_acc = np.zeros(mecs.count, dtype=bool)
    has_acc[cmec[acc_choice & product.choice_accepting]] = True
    goal: np.ndarray = acc_choice & (
        product.choice_accepting | (~has_acc[np.maximum(cmec, 0)] & (product.choice_marks != 0))
    )
    return goal


def _value_one_strategy(
    product: EPMDP,
    mecs: MECDecomposition,
    one: np.ndarray,
    strategy: np.ndarray,
    fast: bool,
    path_weights: np.ndarray | None = None,
) -> np.ndarray:
    """The strategy on the value-1 states: goal states (owning a goal choice) take it;
    accepting-MEC states move inside their MEC, other value-1 states only to value-1
    states, towards the goal states (an attractor, made fast)."""
    in_acc = mecs.accepting_states()
    goal = _goal_choices(product, mecs)
    goal_c = np.nonzero(goal)[0]
    owner = choice_owner(product)
    strategy = strategy.copy()
    gstates, first = np.unique(owner[goal_c], return_index=True)
    strategy[gstates] = goal_c[first]
    gmask = np.zeros(product.num_states, dtype=bool)
    gmask[gstates] = True
    allowed = (choices_inside(product, one) & ~in_acc[owner]) | mecs.accepting_choices()
    _, strategy = attractor(product, gmask, allowed, strategy, path_weights)
    if fast:
        strategy = fastest(product, one & ~gmask, allowed, strategy)
    return strategy


def max_probability_product(
    product: EPMDP,
    *,
    precision: float = PRECISION,
    exact: bool | None = None,
    fast: bool = True,
    strategy: bool = True,
    max_sweeps: int = 10_000_000,
    path_weights: np.ndarray | None = None,
) -> PmaxResult:
    """Pmax of the EP-MDP's task from its initial distribution (see the module docs).

    ``precision``, ``exact``: of the reachability analysis
    (:func:`~ltlrl.analysis.reachability.max_reachability`). ``fast``: polish the
    strategy by a few policy-iteration rounds towards the fewest expected steps to the
    next accepting step (resp. to leave the undecided region), among optimal choices
    (:mod:`ltlrl.analysis.fastest`); otherwise the most-likely-path attractors alone.
    ``strategy=False``: Pmax, its bounds and the values only (``strategy`` is None).
    ``max_sweeps``: of the interval iteration (the bounds stay sound, only wider).
    ``path_weights`` (per transition, default the probabilities): what the value-1
    states' most likely paths are measured by. A planner on an estimate passes lower
    confidence bounds, so that among choices of value 1 its plan takes well-sampled
    ones rather than ones whose rare outcomes have not been seen yet (which look the
    most likely).
    """
    t0 = time.perf_counter()
    mecs = mec_decomposition(product, accepting_only=True)
    in_acc = mecs.accepting_states()
    release()  # the decomposition's work arrays
    t_mec = time.perf_counter() - t0
    reach = max_reachability(
        product,
        in_acc,
        precision=precision,
        exact=exact,
        fast=fast,
        one_strategy=False,
        strategy=strategy,
        max_sweeps=max_sweeps,
    )
    chosen: np.ndarray | None = None
    if strategy:
        t1 = time.perf_counter()
        chosen = _value_one_strategy(product, mecs, reach.one, reach.strategy, fast, path_weights)
        reach.strategy = chosen
        reach.phases["strategy"] += time.perf_counter() - t1
    values = reach.values
    pmax = float(np.dot(product.init_probs, values[product.init_states]))
    lo = float(np.dot(product.init_probs, reach.lower[product.init_states]))
    hi = float(np.dot(product.init_probs, reach.upper[product.init_states]))
    return PmaxResult(
        pmax=min(max(pmax, lo, 0.0), hi, 1.0),
        pmax_lower=max(lo, 0.0),
        pmax_upper=min(hi, 1.0),
        values=values,
        strategy=chosen,
        product=product,
        mec_count=mecs.count,
        accepting_mec_states=in_acc,
        seconds=time.perf_counter() - t0,
        phases={"mec": t_mec, **reach.phases},
        mecs=mecs,
        reach=reach,
    )


def max_probability(
    model: PLMDP,
    task: Task,
    *,
    frontier: bool = True,
    precision: float = PRECISION,
    exact: bool | None = None,
    fast: bool = True,
    strategy: bool = True,
) -> PmaxResult:
    """Pmax of ``task`` (LTL text, ``Formula`` or ``LDGBA``) on ``model`` from its initial
    state; ``seconds`` includes translation and product construction. Pmax alone
    (``strategy=False``) is decided by the product without the frontier as well
    (``frontier=False``: generalized acceptance inside its MECs), up to 2^K smaller."""
    t0 = time.perf_counter()
    product = build_product(model, task_automaton(task), frontier=frontier)
    res = max_probability_product(
        product, precision=precision, exact=exact, fast=fast, strategy=strategy
    )
    res.seconds = time.perf_counter() - t0
    return res


def max_probability_each_state(
    model: PLMDP,
    task: Task,
    *,
    frontier: bool = True,
    precision: float = PRECISION,
    exact: bool | None = None,
) -> np.ndarray:
    """Pmax when starting in each MDP state s (label drawn from p_L(s, ·); a fixed
    ``initial_label`` of the model is ignored), as an array over MDP states.

    One product holds every state's fresh start states (s, l, q0, T0) beside x0
    (``build_product(..., starts=...)``), and one analysis answers for all of them.
    ``exact=False``: the midpoints of the sound bounds, without policy iteration.
    """
    aut = task_automaton(task)
    product = build_product(model, aut, frontier=frontier, starts=np.arange(model.num_states))
    res = max_probability_product(
        product, precision=precision, exact=exact, fast=False, strategy=exact is not False
    )
    return res.per_mdp_state()
