"""The embedded product MDP (EP-MDP) of a PL-MDP and an E-LDGBA, as flat arrays.

A product state is x = (s, l, q, T): MDP state, current label, automaton state and the
E-LDGBA's frontier T of acceptance sets not yet visited (a bitmask). Label reading
follows the paper's Def. 4: an MDP action a at x moves to (s', l', δ(q, l), T') with
probability p_S(s, a, s') · p_L(s', l'): the automaton reads the label of the state
being left. An ε-action (an LDGBA jump q → p) moves to (s, l, p, T) with probability 1.

Every automaton/frontier step (the frontier rule of eq. 1, accepting flags, marks,
ε-jumps) and the numbering of product states come from :mod:`ltlrl.embedded`, which the
learner uses too: ``state_key[x]`` is the learner's key of product state x. With
``frontier=False`` the plain product is built instead (T is always 0; a step is
accepting when it carries every mark), which is what the paper's Example 1 contrasts
with.

Automaton edges that do not exist lead to one absorbing, non-accepting sink state.
Only the part reachable from the initial states is built, level by level with numpy
(no Python loop over the Cartesian product).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ltlrl.automata.ldgba import LDGBA
from ltlrl.embedded import EmbeddedAutomaton, label_table
from ltlrl.errors import check_propositions
from ltlrl.models.plmdp import PLMDP

EPSILON = -1  # choice_action of an ε-action (an automaton jump)
SINK = -2  # choice_action of the sink's self-loop

_DENSE_LIMIT = 1 << 25

#: The paper's reward and discount of eqs. 6-7 (r_F, γ_F): the semantic layer's defaults.
PAPER_R_F = 0.99
PAPER_GAMMA_F = 0.9999

#: δ and marks per (automaton state, model label): :func:`ltlrl.embedded.label_table`.
automaton_table = label_table


@dataclass(frozen=True, eq=False)
class EPMDP:
    """The reachable EP-MDP. Choices of state x are rows ``choice_ptr[x]:choice_ptr[x+1]``.

    ``choice_action[c]`` is an MDP action index, ``EPSILON`` or ``SINK``;
    ``choice_jump[c]`` the automaton target of an ε-action (else -1);
    ``choice_accepting[c]`` whether the step is accepting (every successor of a choice
    shares it) and ``choice_marks[c]`` the automaton marks of the step (bitmask).
    Successors of choice c are ``trans_next[trans_ptr[c]:trans_ptr[c+1]]`` with
    ``trans_prob``. ``init_states``/``init_probs``: the distribution of x0 (the initial
    label may be random). ``embedded`` holds the automaton/frontier step tables and
    ``state_key`` each state's key (:mod:`ltlrl.embedded`).
    """

    model: PLMDP
    automaton: LDGBA
    frontier: bool
    state_s: np.ndarray
    state_label: np.ndarray
    state_q: np.ndarray
    state_T: np.ndarray
    choice_ptr: np.ndarray
    choice_action: np.ndarray
    choice_jump: np.ndarray
    choice_accepting: np.ndarray
    choice_marks: np.ndarray
    trans_ptr: np.ndarray
    trans_next: np.ndarray
    trans_prob: np.ndarray
    init_states: np.ndarray
    init_probs: np.ndarray
    state_key: np.ndarray  # int64: key of (s, l, q, T) in embedded's KeySpace (-1: the sink)
    embedded: EmbeddedAutomaton
    sink: int  # index of the sink state, or -1 when it is unreachable

    @property
    def num_states(self) -> int:
        return len(self.state_s)

    @property
    def num_choices(self) -> int:
        return len(self.choice_action)

    @property
    def num_transitions(self) -> int:
        return len(self.trans_next)

    @property
    def acceptance_sets(self) -> int:
        return self.automaton.acceptance_sets

    def choice_state(self) -> np.ndarray:
        """The product state owning each choice."""
        return np.repeat(np.arange(self.num_states), np.diff(self.choice_ptr))

    def trans_choice(self) -> np.ndarray:
        """The choice owning each transition."""
        return np.repeat(np.arange(self.num_choices), np.diff(self.trans_ptr))

    def decode(self, x: int) -> tuple[str, frozenset[str], int, frozenset[int]]:
        """(MDP state name, label, automaton state, frontier) of product state x."""
        if x == self.sink:
            return ("sink", frozenset(), -1, frozenset())
        s = int(self.state_s[x])
        T = int(self.state_T[x])
        return (
            self.model.state_names[s],
            self.model.label_names(int(self.state_label[x])),
            int(self.state_q[x]),
            frozenset(i for i in range(self.acceptance_sets) if T >> i & 1),
        )

    def choice_name(self, c: int) -> str:
        a = int(self.choice_action[c])
        if a == EPSILON:
            return f"eps->{int(self.choice_jump[c])}"
        if a == SINK:
            return "sink"
        return self.model.action_names[a]

    def rewards(
        self, r_f: float = PAPER_R_F, gamma_f: float = PAPER_GAMMA_F
    ) -> tuple[np.ndarray, np.ndarray]:
        """Per-choice reward and discount of the paper's eqs. 6-7: an accepting step earns
        1 - r_F and is discounted by r_F; every other step earns 0, discounted by γ_F."""
        acc = self.choice_accepting
        return np.where(acc, 1.0 - r_f, 0.0), np.where(acc, r_f, gamma_f)


def _ranges(ptr: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each i in idx the indices ptr[i]..ptr[i+1]-1: (owner position, index)."""
    counts = (ptr[idx + 1] - ptr[idx]).astype(np.int64)
    owner = np.repeat(np.arange(len(idx)), counts)
    starts = np.repeat(ptr[idx], counts)
    offsets = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    return owner, starts + offsets


class _Index:
    """Product-state keys → dense indices, in discovery order."""

    def __init__(self, keyspace: int):
        self.dense = np.full(keyspace, -1, dtype=np.int64) if keyspace <= _DENSE_LIMIT else None
        self.table: dict[int, int] = {}
        self.keys: list[np.ndarray] = []
        self.n = 0

    def add(self, keys: np.ndarray) -> np.ndarray:
        """Register keys (unique); return the ones that are new."""
        if self.dense is not None:
            new = keys[self.dense[keys] < 0]
            self.dense[new] = np.arange(self.n, self.n + len(new))
        else:
            new = np.array([k for k in keys.tolist() if k not in self.table], dtype=np.int64)
            for i, k in enumerate(new.tolist()):
                self.table[k] = self.n + i
        self.n += len(new)
        self.keys.append(new)
        return new

    def lookup(self, keys: np.ndarray) -> np.ndarray:
        if self.dense is not None:
            return self.dense[keys]
        return np.array([self.table[k] for k in keys.tolist()], dtype=np.int64)


def build_product(model: PLMDP, aut: LDGBA, *, frontier: bool = True, starts=None) -> EPMDP:
    """The reachable EP-MDP of ``model`` and ``aut`` (see the module docstring).

    ``starts`` (MDP states, optional): the product also holds what is reachable from each
    one's fresh start (s, l, q0, T0) for every label l of p_L(s), beside x0, so that one
    product answers "from every start state" (x0's distribution is unchanged).

    :class:`~ltlrl.errors.UnknownPropositionError` if ``aut`` reads a proposition that
    ``model`` does not declare (most likely a typo: it would silently be always false);
    a declared proposition that no state ever labels is fine."""
    check_propositions(aut.aps, model)
    emb = EmbeddedAutomaton.build(model, aut, frontier=frontier)
    labels = emb.labels
    L = emb.num_labels
    NT = emb.num_frontiers
    QNT = emb.num_q * NT
    keyspace = emb.keys(model.num_states)
    lab_index = np.searchsorted(labels, model.label_set)  # label entry -> label index
    decode = keyspace.decode

    s0 = model.initial
    if model.initial_label is not None:
        init_li = np.array([np.searchsorted(labels, model.initial_label)])
        init_p = np.array([1.0])
    else:
        lo, hi = model.label_ptr[s0], model.label_ptr[s0 + 1]
        init_li = lab_index[lo:hi]
        init_p = model.label_prob[lo:hi]
    init_keys = (s0 * L + init_li.astype(np.int64)) * QNT + emb.initial_qt

    index = _Index(keyspace.size)
    SINK_KEY = -1
    # Per level: choice records (owner key, action, jump, accepting, marks) and their
    # transitions (choice position within the level, next key, prob).
    ch_owner, ch_action, ch_jump, ch_acc, ch_marks, ch_ntrans = [], [], [], [], [], []
    tr_next, tr_prob = [], []

    ukeys, inv = np.unique(init_keys, return_inverse=True)
    init_probs_u = np.bincount(inv, weights=init_p)
    seeds = ukeys
    if starts is not None and len(starts):
        lowner, lab = _ranges(model.label_ptr, np.asarray(starts, dtype=np.int64))
        extra = (
            np.asarray(starts, dtype=np.int64)[lowner] * L + lab_index[lab]
        ) * QNT + emb.initial_qt
        seeds = np.unique(np.concatenate([ukeys, extra]))
    frontier_keys = index.add(seeds)
    while len(frontier_keys):
        s, li, q, T = decode(frontier_keys)
        base = s * L + li  # key = base · QNT + qt
        qt = q * NT + T
        # MDP actions: the automaton/frontier step at the current label.
        own, c = _ranges(model.choice_ptr, s)
        k = qt[own] * L + li[own]
        qt2 = emb.qt_next[k].astype(np.int64)
        acc = emb.qt_accepting[k]
        M = emb.qt_marks[k]
        dead = qt2 < 0
        towner, t = _ranges(model.trans_ptr, c)
        s_next = model.trans_next[t]
        p_next = model.trans_prob[t]
        lowner, lab = _ranges(model.label_ptr, s_next)
        tchoice = towner[lowner]
        keys = (s_next[lowner].astype(np.int64) * L + lab_index[lab]) * QNT + np.maximum(
            qt2[tchoice], 0
        )
        keys = np.where(dead[tchoice], SINK_KEY, keys)
        probs = p_next[lowner] * model.label_prob[lab]
        # Dead choices: one transition to the sink with probability 1.
        alive_t = ~dead[tchoice]
        keys_mdp = np.concatenate([keys[alive_t], np.full(dead.sum(), SINK_KEY)])
        probs_mdp = np.concatenate([probs[alive_t], np.ones(dead.sum())])
        chpos_mdp = np.concatenate([tchoice[alive_t], np.nonzero(dead)[0]])
        # ε-actions.
        jown, j = _ranges(emb.qt_jump_ptr, qt)
        jkeys = base[jown] * QNT + emb.qt_jump[j]
        n_mdp = len(c)
        owners = np.concatenate([frontier_keys[own], frontier_keys[jown]])
        ch_owner.append(owners)
        ch_action.append(np.concatenate([model.choice_action[c], np.full(len(j), EPSILON)]))
        ch_jump.append(np.concatenate([np.full(n_mdp, -1), emb.qt_jump[j] // NT]))
        ch_acc.append(np.concatenate([acc, np.zeros(len(j), dtype=bool)]))
        ch_marks.append(np.concatenate([M, np.zeros(len(j), dtype=np.int64)]))
        all_pos = np.concatenate([chpos_mdp, n_mdp + np.arange(len(j))])
        all_keys = np.concatenate([keys_mdp, jkeys])
        all_probs = np.concatenate([probs_mdp, np.ones(len(j))])
        order = np.argsort(all_pos, kind="stable")
        ch_ntrans.append(np.bincount(all_pos, minlength=n_mdp + len(j)))
        tr_next.append(all_keys[order])
        tr_prob.append(all_probs[order])
        nxt = np.unique(all_keys[all_keys >= 0])
        frontier_keys = index.add(nxt)

    keys_all = np.concatenate(index.keys)
    n = len(keys_all)
    owner = index.lookup(np.concatenate(ch_owner))
    # Group choices by owner state (stable keeps MDP actions before ε-actions).
    ch_order = np.argsort(owner, kind="stable")
    ntrans = np.concatenate(ch_ntrans)
    level_tr_ptr = np.zeros(len(ntrans) + 1, dtype=np.int64)
    level_tr_ptr[1:] = np.cumsum(ntrans)
    tn_keys = np.concatenate(tr_next)
    tp = np.concatenate(tr_prob)
    sink_used = bool((tn_keys == SINK_KEY).any())
    sink = n if sink_used else -1
    tn = np.where(tn_keys == SINK_KEY, sink, 0)
    ok = tn_keys >= 0
    tn[ok] = index.lookup(tn_keys[ok])
    # Reorder transitions to follow the choice order.
    tr_owner, tr_idx = _ranges(level_tr_ptr, ch_order)
    trans_next = tn[tr_idx].astype(np.int32)
    trans_prob = tp[tr_idx]
    counts = ntrans[ch_order]
    choice_action = np.concatenate(ch_action)[ch_order].astype(np.int32)
    choice_jump = np.concatenate(ch_jump)[ch_order].astype(np.int32)
    choice_acc = np.concatenate(ch_acc)[ch_order]
    choice_marks = np.concatenate(ch_marks)[ch_order]
    per_state = np.bincount(owner, minlength=n)

    s, li, q, T = decode(keys_all)
    state_label = labels[li]
    state_key = keys_all.astype(np.int64)
    if sink_used:  # the sink: one self-loop, never accepting
        state_key = np.append(state_key, -1)
        s = np.append(s, -1)
        state_label = np.append(state_label, 0)
        q = np.append(q, -1)
        T = np.append(T, 0)
        per_state = np.append(per_state, 1)
        choice_action = np.append(choice_action, SINK)
        choice_jump = np.append(choice_jump, -1)
        choice_acc = np.append(choice_acc, False)
        choice_marks = np.append(choice_marks, 0)
        counts = np.append(counts, 1)
        trans_next = np.append(trans_next, np.int32(sink))
        trans_prob = np.append(trans_prob, 1.0)
    choice_ptr = np.zeros(len(per_state) + 1, dtype=np.int64)
    choice_ptr[1:] = np.cumsum(per_state)
    trans_ptr = np.zeros(len(counts) + 1, dtype=np.int64)
    trans_ptr[1:] = np.cumsum(counts)
    arrays = dict(
        state_s=s.astype(np.int32),
        state_label=state_label.astype(np.int64),
        state_q=q.astype(np.int32),
        state_T=T.astype(np.int64),
        choice_ptr=choice_ptr,
        choice_action=choice_action,
        choice_jump=choice_jump,
        choice_accepting=choice_acc.astype(bool),
        choice_marks=choice_marks.astype(np.int64),
        trans_ptr=trans_ptr,
        trans_next=trans_next,
        trans_prob=trans_prob,
        init_states=index.lookup(ukeys),
        init_probs=init_probs_u,
        state_key=state_key,
    )
    for a in arrays.values():
        a.flags.writeable = False  # shared by analysis and learning: never changed in place
    return EPMDP(model=model, automaton=aut, frontier=frontier, sink=sink, embedded=emb, **arrays)
