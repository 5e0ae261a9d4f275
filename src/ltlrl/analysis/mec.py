"""Maximal end components (MECs) of an EP-MDP.

An end component is a set of states with, for each of them, a non-empty set of
*internal* choices whose successors all stay in the set, such that the graph of the
internal choices is strongly connected. The maximal ones partition part of the state
space and are computed by iterative refinement: take the strongly connected components
(SCCs) of the graph of the remaining choices, drop every choice with a successor outside
its owner's SCC, and search again only the SCCs that lost a choice, until none does
(a compiled work list: :func:`ltlrl.analysis.kernels.mec`). States left without a choice
belong to no MEC.

A MEC is *accepting* when the marks of its internal choices cover all K acceptance
sets, ``(1 << K) - 1``: a strategy that stays inside and uses every internal choice
infinitely often then satisfies the generalized Büchi condition.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ltlrl.analysis import kernels
from ltlrl.product import EPMDP


@dataclass(frozen=True, eq=False)
class MEC:
    """One maximal end component: its states and internal (global) choice indices, both
    sorted, and the union of the marks of the internal choices."""

    states: np.ndarray
    choices: np.ndarray
    marks: int
    accepting: bool

    def __len__(self) -> int:
        return len(self.states)


@dataclass(frozen=True, eq=False)
class MECDecomposition:
    """The MECs as arrays: ``state_mec[x]`` the MEC of state x (-1: none),
    ``internal_choices[c]`` whether choice c is internal to its owner's MEC (the owners
    are read from ``choice_ptr``, the product's), ``marks[i]`` and ``accepting[i]`` per
    MEC; ``rounds`` is kept for callers (the work list has no global rounds: 1).
    :attr:`choice_mec` is made from them when asked for: an int64 per choice that the
    analysis itself does not need held."""

    state_mec: np.ndarray
    internal_choices: np.ndarray
    choice_ptr: np.ndarray
    marks: np.ndarray
    accepting: np.ndarray
    rounds: int

    @property
    def count(self) -> int:
        return len(self.marks)

    @property
    def choice_mec(self) -> np.ndarray:
        """The MEC each choice is internal to (-1: not internal), int64."""
        owner = kernels.owners(self.choice_ptr)
        out: np.ndarray = np.where(self.internal_choices, self.state_mec[owner], -1)
        return out

    @property
    def internal(self) -> np.ndarray:
        """Bool mask of the choices internal to some MEC."""
        return self.internal_choices.copy()

    def accepting_states(self) -> np.ndarray:
        """Bool mask of the states lying in an accepting MEC."""
        m = self.state_mec
        out = np.zeros(len(m), dtype=bool)
        inside = m >= 0
        out[inside] = self.accepting[m[inside]]
        return out

    def accepting_choices(self) -> np.ndarray:
        """Bool mask of the choices internal to an accepting MEC."""
        out: np.ndarray = (
            self.internal_choices & self.accepting_states()[kernels.owners(self.choice_ptr)]
        )
        return out

    def components(self) -> list[MEC]:
        """The MECs as :class:`MEC` values, in order of their index."""

        def groups(mec_of: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            members = np.nonzero(mec_of >= 0)[0]
            members = members[np.argsort(mec_of[members], kind="stable")]
            bounds = np.searchsorted(mec_of[members], np.arange(self.count + 1))
            return members, bounds

        s_members, s_bounds = groups(self.state_mec)
        c_members, c_bounds = groups(self.choice_mec)
        return [
            MEC(
                states=s_members[s_bounds[i] : s_bounds[i + 1]],
                choices=c_members[c_bounds[i] : c_bounds[i + 1]],
                marks=int(self.marks[i]),
                accepting=bool(self.accepting[i]),
            )
            for i in range(self.count)
        ]


def mec_decomposition(product: EPMDP, *, accepting_only: bool = False) -> MECDecomposition:
    """All MECs of ``product`` as arrays (see the module docstring; the refinement is
    :func:`ltlrl.analysis.kernels.mec`). MECs are numbered by their smallest state.

    ``accepting_only``: the accepting MECs alone (all that Pmax and its strategy need);
    the refinement then drops at once every block whose choices miss an acceptance set,
    instead of refining it down to its own MECs."""
    n = product.num_states
    need = (1 << product.acceptance_sets) - 1 if accepting_only else 0
    block, active, _ = kernels.mec(
        product.choice_ptr,
        product.trans_ptr,
        product.trans_next,
        np.ones(product.num_choices, dtype=bool),
        np.ones(n, dtype=bool),
        np.asarray(product.choice_marks, dtype=np.int64),
        need,
    )
    cs = kernels.owners(product.choice_ptr)  # int32: half choice_owner's memory
    has_choice = np.bincount(cs[active], minlength=n) > 0
    # Renumber the blocks of states keeping a choice as MECs 0..m-1.
    members = np.nonzero(has_choice)[0]
    uniq, first, mec_of = np.unique(block[members], return_index=True, return_inverse=True)
    rank = np.empty(len(uniq), dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(uniq))
    state_mec = np.full(n, -1, dtype=np.int64)
    state_mec[members] = rank[mec_of]
    count = len(uniq)
    marks = np.zeros(count, dtype=np.int64)
    if active.any():
        np.bitwise_or.at(marks, state_mec[cs[active]], product.choice_marks[active])
    full = (1 << product.acceptance_sets) - 1
    accepting = (marks & full) == full
    return MECDecomposition(
        state_mec=state_mec,
        internal_choices=active,
        choice_ptr=product.choice_ptr,
        marks=marks,
        accepting=accepting,
        rounds=1,
    )


def maximal_end_components(product: EPMDP) -> list[MEC]:
    """The maximal end components of ``product`` (states and internal choices)."""
    return mec_decomposition(product).components()


def accepting_mec_states(product: EPMDP) -> np.ndarray:
    """Bool mask of the states that lie in an accepting MEC."""
    return mec_decomposition(product).accepting_states()
