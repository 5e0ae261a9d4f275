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
Only the part reachable from the initial states is built, breadth-first level by level
in one compiled pass (:func:`_explore`, an open-addressing table from keys to indices),
each level's new states numbered in increasing key order.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from ltlrl.automata.ldgba import LDGBA
from ltlrl.csr import row_ranges
from ltlrl.embedded import PAPER_GAMMA_F, PAPER_R_F, EmbeddedAutomaton
from ltlrl.errors import check_propositions
from ltlrl.models.plmdp import PLMDP

EPSILON = -1  # choice_action of an ε-action (an automaton jump)
SINK = -2  # choice_action of the sink's self-loop

__all__ = ["EPMDP", "build_product", "PAPER_R_F", "PAPER_GAMMA_F", "EPSILON", "SINK"]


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


#: States are int32 (successors, the key map): a product must have fewer (the sink too).
_MAX_STATES = 2**31 - 2


def _dense_limit(model: PLMDP) -> int:
    """The largest key space that :func:`_explore` maps by a plain array (8 bytes a key):
    4 Mi keys (32 MB) or eight keys per (state, label) pair of the model, whichever is
    more. A hash table over a product with a state per pair takes at least 32 bytes a
    state (16 a slot, at most half full), as much as the array at that limit, and each
    lookup probes."""
    return max(1 << 22, 8 * int(model.label_ptr[-1]))


@njit(cache=True, inline="always")
def _slot(hkeys: np.ndarray, key: int, shift: int) -> np.int64:
    """The open-addressing slot of ``key`` (its own, or the empty one it would take) in a
    table of 2^(64 - shift) slots."""
    mask = len(hkeys) - 1
    i = np.int64((np.uint64(key) * np.uint64(0x9E3779B97F4A7C15)) >> np.uint64(shift))
    while hkeys[i] != -1 and hkeys[i] != key:
        i = (i + 1) & mask
    return i


@njit(cache=True)
def _grow(a: np.ndarray, need: int) -> np.ndarray:
    if need <= len(a):
        return a
    out = np.empty(max(need, 2 * len(a)), dtype=a.dtype)
    out[: len(a)] = a
    return out


@njit(cache=True)
def _explore(
    seeds: np.ndarray,
    m_choice_ptr: np.ndarray,
    m_choice_action: np.ndarray,
    m_trans_ptr: np.ndarray,
    m_trans_next: np.ndarray,
    m_trans_prob: np.ndarray,
    m_label_ptr: np.ndarray,
    lab_index: np.ndarray,
    m_label_prob: np.ndarray,
    qt_next: np.ndarray,
    qt_acc: np.ndarray,
    qt_marks: np.ndarray,
    qt_jump_ptr: np.ndarray,
    qt_jump: np.ndarray,
    L: int,
    QNT: int,
    NT: int,
    dense: int,
) -> tuple[
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
]:
    """The reachable product from the (sorted, unique) ``seeds`` keys, breadth-first
    level by level, each level's new keys numbered in increasing order (the order the
    module docstring's numpy construction gives). Successors are state indices (int32),
    the sink is n, one past the last state (the caller adds it if it is used).

    ``dense`` > 0: the key space has that many keys and the key -> index map is an
    array over all of them (one read per lookup, no probing); otherwise an
    open-addressing hash table. The map's values and the successors are int32: more
    states than that raise ValueError."""
    if dense > 0:
        cap = dense
        shift = -1
        hkeys = np.empty(0, dtype=np.int64)
        hvals = np.full(dense, -1, dtype=np.int32)
    else:
        cap = 1 << 12
        shift = 52
        while cap < 4 * len(seeds):
            cap <<= 1
            shift -= 1
        hkeys = np.full(cap, -1, dtype=np.int64)
        hvals = np.empty(cap, dtype=np.int32)
    # Per MDP state, the most transitions one product state over it can have.
    S = len(m_choice_ptr) - 1
    bound = np.zeros(S, dtype=np.int64)
    for s in range(S):
        for c in range(m_choice_ptr[s], m_choice_ptr[s + 1]):
            for t in range(m_trans_ptr[c], m_trans_ptr[c + 1]):
                s2 = m_trans_next[t]
                bound[s] += m_label_ptr[s2 + 1] - m_label_ptr[s2]
    # First capacities: one product state per (state, label) pair of the model. Memory
    # not written to is never touched (no page is mapped for it), so a generous first
    # guess costs nothing and spares the copies of growing by doubling.
    guess_c, guess_t = 1024, 4096
    for s in range(S):
        nl = m_label_ptr[s + 1] - m_label_ptr[s]
        guess_c += nl * (m_choice_ptr[s + 1] - m_choice_ptr[s])
        guess_t += nl * bound[s]
    ch_count = np.empty(guess_c, dtype=np.int64)  # transitions per choice
    ch_action = np.empty(guess_c, dtype=np.int32)
    ch_jump = np.empty(guess_c, dtype=np.int32)
    ch_acc = np.empty(guess_c, dtype=np.bool_)
    ch_marks = np.empty(guess_c, dtype=np.int64)
    guess_n = max(16, len(seeds), m_label_ptr[-1])
    st_count = np.empty(guess_n, dtype=np.int64)  # choices per state
    t_key = np.empty(guess_t, dtype=np.int64)
    t_prob = np.empty(guess_t)
    newbuf = np.empty(1024, dtype=np.int64)
    keys = np.empty(guess_n, dtype=np.int64)
    n = 0
    for k in seeds:
        if dense > 0:
            hvals[k] = n
        else:
            i = _slot(hkeys, k, shift)
            hkeys[i] = k
            hvals[i] = n
        keys[n] = k
        n += 1
    nc = 0
    nt = 0
    lo, hi = 0, n
    while lo < hi:
        level_t0 = nt
        st_count = _grow(st_count, hi)
        for xi in range(lo, hi):
            key = keys[xi]
            qt = key % QNT
            base = key // QNT
            li = base % L
            s = base // L
            c0 = nc
            nj = qt_jump_ptr[qt + 1] - qt_jump_ptr[qt]
            need_c = nc + m_choice_ptr[s + 1] - m_choice_ptr[s] + nj
            if need_c > len(ch_count):
                ch_count = _grow(ch_count, need_c)
                ch_action = _grow(ch_action, need_c)
                ch_jump = _grow(ch_jump, need_c)
                ch_acc = _grow(ch_acc, need_c)
                ch_marks = _grow(ch_marks, need_c)
            need_t = nt + bound[s] + nj
            if need_t > len(t_key):
                t_key = _grow(t_key, need_t)
                t_prob = _grow(t_prob, need_t)
            for c in range(m_choice_ptr[s], m_choice_ptr[s + 1]):
                k = qt * L + li
                qt2 = qt_next[k]
                ch_action[nc] = m_choice_action[c]
                ch_jump[nc] = -1
                ch_acc[nc] = qt_acc[k]
                ch_marks[nc] = qt_marks[k]
                t_start = nt
                if qt2 < 0:
                    t_key[nt] = -1
                    t_prob[nt] = 1.0
                    nt += 1
                else:
                    for t in range(m_trans_ptr[c], m_trans_ptr[c + 1]):
                        s2 = m_trans_next[t]
                        p = m_trans_prob[t]
                        a, b = m_label_ptr[s2], m_label_ptr[s2 + 1]
                        for e in range(a, b):
                            t_key[nt] = (s2 * L + lab_index[e]) * QNT + qt2
                            t_prob[nt] = p * m_label_prob[e]
                            nt += 1
                ch_count[nc] = nt - t_start
                nc += 1
            for j in range(qt_jump_ptr[qt], qt_jump_ptr[qt + 1]):
                ch_action[nc] = -1  # EPSILON
                ch_jump[nc] = qt_jump[j] // NT
                ch_acc[nc] = False
                ch_marks[nc] = 0
                ch_count[nc] = 1
                t_key[nt] = base * QNT + qt_jump[j]
                t_prob[nt] = 1.0
                nt += 1
                nc += 1
            st_count[xi] = nc - c0
        # This level's new keys (first marked in the table), numbered in increasing order.
        nnew = 0
        for t in range(level_t0, nt):
            k = t_key[t]
            if k < 0:
                continue
            if dense > 0:
                if hvals[k] != -1:
                    continue
                hvals[k] = -2
            else:
                i = _slot(hkeys, k, shift)
                if hkeys[i] != -1:
                    continue
                hkeys[i] = k
                hvals[i] = -2
            newbuf = _grow(newbuf, nnew + 1)
            newbuf[nnew] = k
            nnew += 1
            if dense <= 0 and 2 * (n + nnew) > len(hkeys):  # rehash at half load
                old_k, old_v = hkeys, hvals
                shift -= 1
                hkeys = np.full(2 * len(old_k), -1, dtype=np.int64)
                hvals = np.empty(2 * len(old_k), dtype=np.int32)
                for q in range(len(old_k)):
                    if old_k[q] != -1:
                        r = _slot(hkeys, old_k[q], shift)
                        hkeys[r] = old_k[q]
                        hvals[r] = old_v[q]
        if n + nnew >= _MAX_STATES:
            raise ValueError("the product has 2**31 - 1 states or more")
        fresh = np.sort(newbuf[:nnew])
        keys = _grow(keys, n + nnew)
        for k in fresh:
            hvals[k if dense > 0 else _slot(hkeys, k, shift)] = n
            keys[n] = k
            n += 1
        lo, hi = hi, n
    # Successor keys to indices; the sink, if used, is state n.
    t_next = np.empty(nt, dtype=np.int32)
    for t in range(nt):
        k = t_key[t]
        if k < 0:
            t_next[t] = n
        else:
            t_next[t] = hvals[k] if dense > 0 else hvals[_slot(hkeys, k, shift)]
    # Views, not copies: the unused tails were never touched.
    return (
        keys[:n],
        st_count[:n],
        ch_count[:nc],
        ch_action[:nc],
        ch_jump[:nc],
        ch_acc[:nc],
        ch_marks[:nc],
        t_next,
        t_prob[:nt],
    )


def build_product(
    model: PLMDP,
    aut: LDGBA,
    *,
    frontier: bool = True,
    starts: np.ndarray | Sequence[int] | None = None,
) -> EPMDP:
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

    ukeys, inv = np.unique(init_keys, return_inverse=True)
    init_probs_u = np.bincount(inv, weights=init_p)
    seeds = ukeys
    if starts is not None and len(starts):
        lowner, lab = row_ranges(model.label_ptr, np.asarray(starts, dtype=np.int64))
        extra = (
            np.asarray(starts, dtype=np.int64)[lowner] * L + lab_index[lab]
        ) * QNT + emb.initial_qt
        seeds = np.unique(np.concatenate([ukeys, extra]))
    (
        keys_all,
        per_state,
        counts,
        choice_action,
        choice_jump,
        choice_acc,
        choice_marks,
        trans_next,
        trans_prob,
    ) = _explore(
        np.asarray(seeds, dtype=np.int64),
        np.asarray(model.choice_ptr, dtype=np.int64),
        np.asarray(model.choice_action, dtype=np.int32),
        np.asarray(model.trans_ptr, dtype=np.int64),
        np.asarray(model.trans_next),  # int32 (no int64 copy); keys are formed in int64
        np.asarray(model.trans_prob, dtype=np.float64),
        np.asarray(model.label_ptr, dtype=np.int64),
        np.asarray(lab_index, dtype=np.int64),
        np.asarray(model.label_prob, dtype=np.float64),
        np.asarray(emb.qt_next, dtype=np.int64),
        np.asarray(emb.qt_accepting, dtype=bool),
        np.asarray(emb.qt_marks, dtype=np.int64),
        np.asarray(emb.qt_jump_ptr, dtype=np.int64),
        np.asarray(emb.qt_jump, dtype=np.int64),
        L,
        QNT,
        NT,
        keyspace.size if keyspace.size <= _dense_limit(model) else 0,
    )
    n = len(keys_all)
    sink_used = bool((trans_next == n).any())
    sink = n if sink_used else -1
    init_index = np.searchsorted(seeds, ukeys)
    # Each array made in its final type at once and its intermediates dropped, so that
    # the builder's peak holds one int64 temporary per state at a time, not five.
    state_key = keys_all.astype(np.int64)
    del keys_all
    s, li, q, T = decode(state_key)
    state_s = s.astype(np.int32)
    state_q = q.astype(np.int32)
    del s, q
    state_label = labels[li].astype(np.int64, copy=False)
    del li
    if sink_used:  # the sink: one self-loop, never accepting
        state_key = np.append(state_key, -1)
        state_s = np.append(state_s, np.int32(-1))
        state_label = np.append(state_label, 0)
        state_q = np.append(state_q, np.int32(-1))
        T = np.append(T, 0)
        per_state = np.append(per_state, 1)
        choice_action = np.append(choice_action, SINK)
        choice_jump = np.append(choice_jump, -1)
        choice_acc = np.append(choice_acc, False)
        choice_marks = np.append(choice_marks, 0)
        counts = np.append(counts, 1)
        trans_next = np.append(trans_next, np.int32(sink))
        trans_prob = np.append(trans_prob, 1.0)
    if NT == 1:  # no frontier: T is 0 everywhere, in pages the system maps only when written
        T = np.zeros(len(state_s), dtype=np.int64)
    choice_ptr = np.zeros(len(per_state) + 1, dtype=np.int64)
    choice_ptr[1:] = np.cumsum(per_state)
    del per_state
    trans_ptr = np.zeros(len(counts) + 1, dtype=np.int64)
    trans_ptr[1:] = np.cumsum(counts)
    del counts
    arrays = dict(
        state_s=state_s,
        state_label=state_label,
        state_q=state_q,
        state_T=T.astype(np.int64, copy=False),
        choice_ptr=choice_ptr,
        choice_action=choice_action,
        choice_jump=choice_jump,
        choice_accepting=choice_acc.astype(bool, copy=False),
        choice_marks=choice_marks.astype(np.int64, copy=False),
        trans_ptr=trans_ptr,
        trans_next=trans_next,
        trans_prob=trans_prob,
        init_states=init_index,
        init_probs=init_probs_u,
        state_key=state_key,
    )
    for a in arrays.values():
        a.flags.writeable = False  # shared by analysis and learning: never changed in place
    return EPMDP(model=model, automaton=aut, frontier=frontier, sink=sink, embedded=emb, **arrays)
