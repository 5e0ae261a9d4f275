"""An optimal strategy on the EP-MDP from Pmax on the product without the frontier.

The product without the frontier (states (s, l, q)) decides Pmax with generalized
acceptance inside its MECs (:func:`~ltlrl.analysis.pmax.max_probability`,
``frontier=False``) and is up to 2^K smaller than the EP-MDP (states (s, l, q, T)). Its
memoryless strategy reaches the accepting MECs with the maximum probability, but with
K >= 2 acceptance sets a memoryless strategy inside such a MEC may be unable to visit
every set (the paper's Example 1). The frontier T is exactly the memory that is
missing, so on the EP-MDP:

* a state whose projection (s, l, q) is not in an accepting MEC takes the choice the
  frontier-free strategy takes there (the same MDP action or ε-jump): the projected
  run is the frontier-free chain, so the accepting MECs are reached with probability
  Pmax;
* inside (the projection of) an accepting MEC the state uses that MEC's internal
  choices only; a state owning one whose step is accepting on the EP-MDP (it hits a set
  of the frontier) takes it, the others follow an attractor towards such states. The
  MEC is strongly connected by its internal choices, so every frontier can be served
  from everywhere in it, and the attractor reaches an accepting step almost surely:
  accepting steps happen infinitely often, which on the EP-MDP is the task.
"""

from __future__ import annotations

import numpy as np

from ltlrl.analysis.graph import attractor, choice_owner
from ltlrl.analysis.pmax import PmaxResult
from ltlrl.product import EPMDP


def _projection(ep: EPMDP, plain: EPMDP) -> np.ndarray:
    """For each EP-MDP state the frontier-free product's state with the same (s, l, q)
    (the sink to the sink); -1 where the frontier-free product has none."""
    lab = max(int(ep.state_label.max(initial=0)), int(plain.state_label.max(initial=0))) + 2
    nq = max(int(ep.state_q.max(initial=0)), int(plain.state_q.max(initial=0))) + 2

    def key(p: EPMDP) -> np.ndarray:
        return (p.state_s.astype(np.int64) * lab + p.state_label + 1) * nq + p.state_q + 1

    pk = key(plain)
    order = np.argsort(pk, kind="stable")
    ek = key(ep)
    pos = np.minimum(np.searchsorted(pk[order], ek), len(pk) - 1)
    return np.where(pk[order][pos] == ek, order[pos], -1)


def lift_strategy(ep: EPMDP, plain: PmaxResult) -> np.ndarray:
    """A deterministic memoryless strategy on ``ep`` (global choice indices) reaching the
    task with probability Pmax, built from ``plain``: :func:`max_probability` on the
    same model and automaton without the frontier, with its strategy (see the module
    docstring). ``ValueError`` if the two products do not fit together."""
    pp = plain.product
    if plain.strategy is None or plain.mecs is None or pp.frontier or not ep.frontier:
        raise ValueError("need a frontier-free Pmax result with a strategy and an EP-MDP")
    proj = _projection(ep, pp)
    if (proj < 0).any():
        raise ValueError("the EP-MDP has states the frontier-free product does not")
    owner = choice_owner(ep)
    # Each EP choice's counterpart: the same position among its state's choices (both
    # products list the MDP's choices, then the ε-jumps, in the same order).
    nch_ep = np.diff(ep.choice_ptr)
    nch_pl = np.diff(pp.choice_ptr)[proj]
    if (nch_ep != nch_pl).any():
        raise ValueError("the products' choices do not correspond")
    offset = np.arange(ep.num_choices) - ep.choice_ptr[owner]
    counterpart = pp.choice_ptr[proj[owner]] + offset
    if (pp.choice_action[counterpart] != ep.choice_action).any() or (
        pp.choice_jump[counterpart] != ep.choice_jump
    ).any():
        raise ValueError("the products' choices do not correspond")
    # Outside the accepting MECs: the frontier-free strategy, choice by choice.
    strategy = ep.choice_ptr[:-1] + (plain.strategy[proj] - pp.choice_ptr[proj])
    # Inside: the MEC's internal choices, towards an accepting step of the EP-MDP.
    in_acc = plain.accepting_mec_states[proj]
    internal = plain.mecs.accepting_choices()[counterpart] & in_acc[owner]
    goal_c = np.nonzero(internal & ep.choice_accepting)[0]
    gstates, first = np.unique(owner[goal_c], return_index=True)
    goal = np.zeros(ep.num_states, dtype=bool)
    goal[gstates] = True
    reached, strategy = attractor(ep, goal, internal, strategy)
    strategy[gstates] = goal_c[first]
    if not reached[in_acc].all():
        raise ValueError("an accepting MEC state cannot reach an accepting step")
    return strategy


__all__ = ["lift_strategy"]
