"""What the learner knows: the structure of the MDP and its own automaton, nothing more.

A :class:`LearnerSpec` is built from a model's *structure* (the number of states, the
enabled actions of each state as ``choice_ptr``/``choice_action``, the initial state, the
label sets that occur, and a fixed initial label if the model has one) and from the
automaton (δ, marks and ε-jumps over those labels, :func:`ltlrl.product.automaton_table`).
It never touches probabilities; samples come from a :class:`~.simulator.Simulator`.

Keys. A learner state x = (s, l, q, T) is encoded as the integer

    key = ((s · L + li) · Q + q) · NT + T  =  (s · L + li) · QNT + qt,   qt = q · NT + T,

where li is the index of label l in :attr:`LearnerSpec.labels` (sorted bitmasks), L the
number of labels, Q the automaton's states, NT = 2^K with the frontier (T a bitmask of
the acceptance sets not yet visited), NT = 1 without it, QNT = Q · NT. This is the key
encoding of :mod:`ltlrl.product`. The Q-table is dense: row ``key`` has
:attr:`LearnerSpec.width` entries; entries 0..A(s)-1 are the MDP choices of s in
``choice_ptr`` order, entries A(s)..A(s)+J(q)-1 the ε-jumps of q in the automaton's
order (the choice order of the EP-MDP's product state), the rest unused.

ε-jumps by pair: ``qt_jump[qt_jump_ptr[qt]:qt_jump_ptr[qt+1]]`` are the pairs
(q', T) that the jumps of q lead to, in the automaton's order (so the kernel never
divides by NT).

Automaton step. ``qt_next[qt · L + li]`` is the automaton/frontier successor qt' of an MDP
step taken at label li (the automaton reads the label of the state being left) or -1 when
the automaton has no edge (the learner then falls into the absorbing sink), and
``qt_accepting[qt · L + li]`` says whether that step is accepting (frontier rule of
:mod:`ltlrl.product`: marks ∩ T ≠ ∅, then T' = T \\ M, an empty T' refilled to F \\ M or
F; without the frontier: every mark present).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ltlrl.automata.ldgba import LDGBA
from ltlrl.models.plmdp import PLMDP
from ltlrl.product import automaton_table

#: Largest dense Q-table (entries) :class:`LearnerSpec` agrees to describe.
MAX_TABLE_ENTRIES = 1 << 28


@dataclass(frozen=True, eq=False)
class LearnerSpec:
    num_states: int          # S
    choice_ptr: np.ndarray   # int64, S+1: choices of s are choice_ptr[s]:choice_ptr[s+1]
    choice_action: np.ndarray  # int32, action index of each choice
    action_names: tuple[str, ...]
    state_names: tuple[str, ...]
    props: tuple[str, ...]
    labels: np.ndarray       # int64, L sorted distinct label bitmasks
    initial_state: int       # s0
    initial_label: int       # label index of a fixed l0, or -1 (l0 is sampled)
    automaton: LDGBA
    num_q: int               # Q
    q0: int
    acceptance_sets: int     # K
    frontier: bool
    jump_ptr: np.ndarray     # int64, Q+1
    jump_to: np.ndarray      # int32
    qt_next: np.ndarray      # int32, QNT*L (-1: no edge, the sink)
    qt_accepting: np.ndarray  # bool, QNT*L
    reachable_qt: np.ndarray  # int32: the (q, T) pairs reachable in automaton + frontier
    width: int               # max_s A(s) + max_q J(q)
    state_actions: np.ndarray  # int32, S: A(s)
    qt_jump_ptr: np.ndarray  # int64, QNT+1: ε-jumps of qt are qt_jump[qt_jump_ptr[qt]:...]
    qt_jump: np.ndarray      # int32: the jump targets as qt' = q' · NT + T

    @classmethod
    def build(cls, model: PLMDP, automaton: LDGBA, *, frontier: bool = True) -> LearnerSpec:
        labels, delta, marks = automaton_table(model, automaton)
        Q = automaton.num_states
        K = automaton.acceptance_sets
        L = len(labels)
        full = (1 << K) - 1
        NT = 1 << K if frontier else 1
        T = np.arange(NT, dtype=np.int64)
        # qt_next[(q * NT + T) * L + li]
        d = np.broadcast_to(delta[:, None, :], (Q, NT, L))
        m = np.broadcast_to(marks[:, None, :], (Q, NT, L))
        Tb = np.broadcast_to(T[None, :, None], (Q, NT, L))
        if frontier:
            acc = (m & Tb) != 0
            T2 = np.where(acc, Tb & ~m, Tb)
            refill = np.where((full & ~m) != 0, full & ~m, full)
            T2 = np.where(acc & (T2 == 0), refill, T2)
        else:
            acc = m == full
            T2 = np.zeros_like(Tb)
        dead = d < 0
        qt_next = np.where(dead, -1, np.maximum(d, 0) * NT + T2).astype(np.int32).ravel()
        qt_acc = (acc & ~dead).ravel()
        jump_ptr = np.zeros(Q + 1, dtype=np.int64)
        jump_ptr[1:] = np.cumsum([len(automaton.jumps(q)) for q in range(Q)])
        jump_to = np.array([t for q in range(Q) for t in automaton.jumps(q)], dtype=np.int32)
        init_label = -1
        if model.initial_label is not None:
            init_label = int(np.searchsorted(labels, model.initial_label))
        choice_ptr = np.ascontiguousarray(model.choice_ptr, dtype=np.int64)
        width = int(np.diff(choice_ptr).max()) + int(np.diff(jump_ptr).max(initial=0))
        reach = _reachable_qt(qt_next, jump_ptr, jump_to, automaton.initial * NT
                              + (full if frontier else 0), NT, L)
        qt_q = np.repeat(np.arange(Q), NT)
        qt_T = np.tile(np.arange(NT), Q)
        nj = np.diff(jump_ptr)[qt_q]
        qt_jump_ptr = np.zeros(Q * NT + 1, dtype=np.int64)
        qt_jump_ptr[1:] = np.cumsum(nj)
        qt_jump = np.array([int(t) * NT + int(T) for q, T in zip(qt_q, qt_T)
                            for t in jump_to[jump_ptr[q]:jump_ptr[q + 1]]], dtype=np.int32)
        spec = cls(
            num_states=model.num_states, choice_ptr=choice_ptr,
            choice_action=np.ascontiguousarray(model.choice_action, dtype=np.int32),
            action_names=model.action_names, state_names=model.state_names,
            props=model.props, labels=labels.astype(np.int64),
            initial_state=int(model.initial), initial_label=init_label, automaton=automaton,
            num_q=Q, q0=int(automaton.initial), acceptance_sets=K, frontier=frontier,
            jump_ptr=jump_ptr, jump_to=jump_to, qt_next=qt_next, qt_accepting=qt_acc,
            reachable_qt=reach, width=width,
            state_actions=np.diff(choice_ptr).astype(np.int32), qt_jump_ptr=qt_jump_ptr,
            qt_jump=qt_jump)
        if spec.num_keys * width > MAX_TABLE_ENTRIES:
            raise ValueError(
                f"the dense Q-table would have {spec.num_keys * width:,} entries "
                f"({spec.num_states} states x {L} labels x {Q} automaton states x {NT} "
                f"frontiers x {width} actions), more than {MAX_TABLE_ENTRIES:,}")
        return spec

    # -- sizes -------------------------------------------------------------------------
    @property
    def num_labels(self) -> int:
        return len(self.labels)

    @property
    def num_frontiers(self) -> int:
        """NT: 2^K with the frontier, else 1."""
        return (1 << self.acceptance_sets) if self.frontier else 1

    @property
    def num_keys(self) -> int:
        return self.num_states * self.num_labels * self.num_q * self.num_frontiers

    @property
    def full_frontier(self) -> int:
        return (1 << self.acceptance_sets) - 1 if self.frontier else 0

    @property
    def initial_qt(self) -> int:
        return self.q0 * self.num_frontiers + self.full_frontier

    # -- keys ------------------------------------------------------------------------
    def label_index(self, label: int) -> int:
        """Index of a label bitmask in :attr:`labels` (ValueError if absent)."""
        i = int(np.searchsorted(self.labels, label))
        if i >= len(self.labels) or self.labels[i] != label:
            raise ValueError(f"label {label:#x} never occurs in the model")
        return i

    def encode(self, s, li, q, T):
        """The key of (s, label index, q, T) (works on arrays too)."""
        return ((np.int64(s) * self.num_labels + li) * self.num_q + q) * self.num_frontiers + T

    def decode(self, key):
        """(s, label index, q, T) of a key (works on arrays too)."""
        NT = self.num_frontiers
        T = key % NT
        rest = key // NT
        q = rest % self.num_q
        rest = rest // self.num_q
        return rest // self.num_labels, rest % self.num_labels, q, T

    def num_actions(self, s: int, q: int) -> tuple[int, int]:
        """(A(s), J(q)): MDP choices of s and ε-jumps of q; row entries 0..A+J-1."""
        return (int(self.choice_ptr[s + 1] - self.choice_ptr[s]),
                int(self.jump_ptr[q + 1] - self.jump_ptr[q]))

    def action_name(self, s: int, q: int, u: int) -> str:
        """A readable name of row entry u at (s, ·, q, ·): an MDP action or ``eps->q'``."""
        a, j = self.num_actions(s, q)
        if u < a:
            return self.action_names[int(self.choice_action[self.choice_ptr[s] + u])]
        if u < a + j:
            return f"eps->{int(self.jump_to[self.jump_ptr[q] + u - a])}"
        raise ValueError(f"no action {u} at state {s}, automaton state {q}")

    def automaton_step(self, q: int, T: int, li: int) -> tuple[int, int, bool] | None:
        """(q', T', accepting) of an MDP step taken at label index li, or None (sink)."""
        NT = self.num_frontiers
        k = (q * NT + T) * self.num_labels + li
        nxt = int(self.qt_next[k])
        if nxt < 0:
            return None
        return nxt // NT, nxt % NT, bool(self.qt_accepting[k])

    def kernel_arrays(self) -> tuple:
        """The structure arrays the learning kernel takes, in its order."""
        return (self.choice_ptr, self.state_actions, self.qt_jump_ptr, self.qt_jump,
                self.qt_next, self.qt_accepting, self.reachable_qt)


def _reachable_qt(qt_next, jump_ptr, jump_to, start, NT, L) -> np.ndarray:
    """(q, T) pairs reachable from ``start`` under any labels and jumps, sorted."""
    seen = {int(start)}
    stack = [int(start)]
    while stack:
        qt = stack.pop()
        q, T = divmod(qt, NT)
        nxt = [int(x) for x in qt_next[qt * L:(qt + 1) * L] if x >= 0]
        nxt += [int(p) * NT + T for p in jump_to[jump_ptr[q]:jump_ptr[q + 1]]]
        for x in nxt:
            if x not in seen:
                seen.add(x)
                stack.append(x)
    return np.array(sorted(seen), dtype=np.int32)
