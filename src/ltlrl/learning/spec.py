"""What the learner knows: the structure of the MDP and its own automaton, nothing more.

A :class:`LearnerSpec` is built from a model's *structure* (the number of states, the
enabled actions of each state as ``choice_ptr``/``choice_action``, the initial state, the
label sets that occur, and a fixed initial label if the model has one) and from the
embedded automaton (:class:`ltlrl.embedded.EmbeddedAutomaton`: the frontier rule,
accepting flags, ε-jumps and the key of a product state, written once and shared with
the exact product). It never touches probabilities; samples come from a
:class:`~.simulator.Simulator`.

The Q-table is dense: row ``key`` (:class:`ltlrl.embedded.KeySpace`) has
:attr:`LearnerSpec.width` entries; entries 0..A(s)-1 are the MDP choices of s in
``choice_ptr`` order, entries A(s)..A(s)+J(q)-1 the ε-jumps of q in the automaton's
order (the choice order of the EP-MDP's product state), the rest unused. So a row entry
u at key ``product.state_key[x]`` is choice ``product.choice_ptr[x] + u`` of the product.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ltlrl.automata.ldgba import LDGBA
from ltlrl.embedded import EmbeddedAutomaton, IntArray, KeySpace
from ltlrl.models.plmdp import PLMDP

if TYPE_CHECKING:
    from ltlrl.product import EPMDP

#: Largest dense Q-table (entries) :class:`LearnerSpec` agrees to describe.
MAX_TABLE_ENTRIES = 1 << 28


@dataclass(frozen=True, eq=False)
class LearnerSpec:
    num_states: int  # S
    choice_ptr: np.ndarray  # int64, S+1: choices of s are choice_ptr[s]:choice_ptr[s+1]
    choice_action: np.ndarray  # int32, action index of each choice
    action_names: tuple[str, ...]
    state_names: tuple[str, ...]
    props: tuple[str, ...]
    initial_state: int  # s0
    initial_label: int  # label index of a fixed l0, or -1 (l0 is sampled)
    embedded: EmbeddedAutomaton
    keys: KeySpace
    width: int  # max_s A(s) + max_q J(q)
    state_actions: np.ndarray  # int32, S: A(s)

    @classmethod
    def build(
        cls,
        model: PLMDP,
        automaton: LDGBA,
        *,
        frontier: bool = True,
        labels: np.ndarray | None = None,
    ) -> LearnerSpec:
        """The structure of ``model`` (over its own labels, or over the alphabet
        ``labels``, a superset: e.g. the one an environment's learner used)."""
        emb = EmbeddedAutomaton.build(model, automaton, frontier=frontier, labels=labels)
        init_label = -1
        if model.initial_label is not None:
            init_label = emb.label_index(model.initial_label)
        return cls._make(
            emb,
            model.choice_ptr,
            model.choice_action,
            model.action_names,
            model.state_names,
            model.props,
            int(model.initial),
            init_label,
        )

    @classmethod
    def structure(
        cls,
        num_states: int,
        action_names: tuple[str, ...],
        props: tuple[str, ...],
        labels: np.ndarray,
        automaton: LDGBA,
        *,
        initial_state: int = 0,
        state_names: tuple[str, ...] | None = None,
        frontier: bool = True,
    ) -> LearnerSpec:
        """A structure without a model: ``num_states`` states each with every action of
        ``action_names`` (in that order), the sorted label alphabet ``labels`` (bitmasks
        over ``props``), l0 sampled. What a learner on an environment knows
        (:mod:`ltlrl.envs.blackbox`): nothing of any probability."""
        emb = EmbeddedAutomaton.over(props, labels, automaton, frontier=frontier)
        nA = len(action_names)
        names = state_names if state_names is not None else tuple(map(str, range(num_states)))
        return cls._make(
            emb,
            np.arange(num_states + 1, dtype=np.int64) * nA,
            np.tile(np.arange(nA, dtype=np.int32), num_states),
            tuple(action_names),
            tuple(names),
            tuple(props),
            int(initial_state),
            -1,
        )

    @classmethod
    def _make(
        cls,
        emb: EmbeddedAutomaton,
        choice_ptr: np.ndarray,
        choice_action: np.ndarray,
        action_names: Iterable[str],
        state_names: Iterable[str],
        props: Iterable[str],
        initial_state: int,
        initial_label: int,
    ) -> LearnerSpec:
        choice_ptr = np.ascontiguousarray(choice_ptr, dtype=np.int64)
        num_states = len(choice_ptr) - 1
        width = int(np.diff(choice_ptr).max()) + int(np.diff(emb.jump_ptr).max(initial=0))
        spec = cls(
            num_states=num_states,
            choice_ptr=choice_ptr,
            choice_action=np.ascontiguousarray(choice_action, dtype=np.int32),
            action_names=tuple(action_names),
            state_names=tuple(state_names),
            props=tuple(props),
            initial_state=initial_state,
            initial_label=initial_label,
            embedded=emb,
            keys=emb.keys(num_states),
            width=width,
            state_actions=np.diff(choice_ptr).astype(np.int32),
        )
        if spec.num_keys * width > MAX_TABLE_ENTRIES:
            raise ValueError(
                f"the dense Q-table would have {spec.num_keys * width:,} entries "
                f"({spec.num_states} states x {spec.num_labels} labels x {spec.num_q} "
                f"automaton states x {spec.num_frontiers} frontiers x {width} actions), "
                f"more than {MAX_TABLE_ENTRIES:,}"
            )
        return spec

    # -- the embedded automaton ----------------------------------------------------------
    @property
    def automaton(self) -> LDGBA:
        return self.embedded.automaton

    @property
    def frontier(self) -> bool:
        return self.embedded.frontier

    @property
    def labels(self) -> np.ndarray:
        """The L sorted distinct label bitmasks (the learner's label alphabet)."""
        return self.embedded.labels

    @property
    def num_labels(self) -> int:
        return self.embedded.num_labels

    @property
    def num_q(self) -> int:
        return self.embedded.num_q

    @property
    def q0(self) -> int:
        return int(self.automaton.initial)

    @property
    def acceptance_sets(self) -> int:
        return self.embedded.acceptance_sets

    @property
    def num_frontiers(self) -> int:
        """NT: 2^K with the frontier, else 1."""
        return self.embedded.num_frontiers

    @property
    def full_frontier(self) -> int:
        return self.embedded.full_frontier

    @property
    def initial_qt(self) -> int:
        return self.embedded.initial_qt

    @property
    def num_keys(self) -> int:
        return self.keys.size

    @property
    def jump_ptr(self) -> np.ndarray:
        return self.embedded.jump_ptr

    @property
    def jump_to(self) -> np.ndarray:
        return self.embedded.jump_to

    @property
    def reachable_qt(self) -> np.ndarray:
        return self.embedded.reachable_qt

    # -- keys ------------------------------------------------------------------------
    def label_index(self, label: int) -> int:
        """Index of a label bitmask in :attr:`labels` (ValueError if absent)."""
        return self.embedded.label_index(label)

    def encode(self, s: IntArray, li: IntArray, q: IntArray, T: IntArray) -> IntArray:
        """The key of (s, label index, q, T) (works on arrays too)."""
        return self.keys.encode(s, li, q, T)

    def decode(self, key: IntArray) -> tuple[IntArray, IntArray, IntArray, IntArray]:
        """(s, label index, q, T) of a key (works on arrays too)."""
        return self.keys.decode(key)

    def num_actions(self, s: int, q: int) -> tuple[int, int]:
        """(A(s), J(q)): MDP choices of s and ε-jumps of q; row entries 0..A+J-1."""
        return (
            int(self.choice_ptr[s + 1] - self.choice_ptr[s]),
            int(self.jump_ptr[q + 1] - self.jump_ptr[q]),
        )

    def row_widths(self) -> np.ndarray:
        """A(s) + J(q) of every key."""
        s, _, q, _ = self.decode(np.arange(self.num_keys, dtype=np.int64))
        widths: np.ndarray = (np.diff(self.choice_ptr)[s] + np.diff(self.jump_ptr)[q]).astype(
            np.int64
        )
        return widths

    def plan_tables(
        self, keys: np.ndarray, entries: np.ndarray, values: np.ndarray, draws: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(values, counts) per key and row entry as a planning learner reports them (the
        run directory, the figures): at each of ``keys`` its plan's ``entries`` holds its
        ``values`` and the ``draws`` of that MDP choice (per MDP choice; 1 for an ε-jump);
        0 elsewhere."""
        q = np.zeros((self.num_keys, self.width))
        counts = np.zeros((self.num_keys, self.width), dtype=np.int64)
        u = np.asarray(entries, dtype=np.int64)
        q[keys, u] = values
        s = self.decode(keys)[0]
        mdp = u < self.state_actions[s]
        n = np.ones(len(keys), dtype=np.int64)
        n[mdp] = draws[self.choice_ptr[s[mdp]] + u[mdp]]
        counts[keys, u] = n
        return q, counts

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
        return self.embedded.step(q, T, li)

    def fits(self, product: EPMDP) -> bool:
        """Whether ``product`` (an :class:`~ltlrl.product.EPMDP`) is built over the same
        structure and embedded automaton, its labels a part of this alphabet (a learner
        on an environment knows every label its labeler can answer; the model that
        scores it may use fewer), so that each product state has a key here whose row
        entries are its choices."""
        e, f = self.embedded, product.embedded
        if not (
            product.model.num_states == self.num_states
            and np.array_equal(product.model.choice_ptr, self.choice_ptr)
            and e.frontier == f.frontier
            and np.isin(f.labels, e.labels).all()
            and np.array_equal(e.qt_jump_ptr, f.qt_jump_ptr)
            and np.array_equal(e.qt_jump, f.qt_jump)
        ):
            return False
        cols = np.searchsorted(e.labels, f.labels)
        return np.array_equal(
            e.qt_next.reshape(-1, e.num_labels)[:, cols], f.qt_next.reshape(-1, f.num_labels)
        )

    def keys_of(self, product: EPMDP) -> np.ndarray:
        """This structure's key of every product state of ``product`` (-1: the sink);
        the product's own keys when it is built over the same alphabet."""
        key = np.asarray(product.state_key, dtype=np.int64)
        if np.array_equal(product.embedded.labels, self.labels):
            return key
        real = key >= 0
        _, li, q, T = product.embedded.keys(self.num_states).decode(np.maximum(key, 0))
        mine = self.encode(
            np.asarray(product.state_s, dtype=np.int64),
            np.searchsorted(self.labels, product.embedded.labels[li]),
            q,
            T,
        )
        return np.where(real, mine, -1)

    def product_policy(self, product: EPMDP, rows: np.ndarray) -> np.ndarray:
        """Global choice indices of ``product`` from row entries per key (``rows``); the
        sink keeps its only choice. ValueError if the product does not :meth:`fit`."""
        if not self.fits(product):
            raise ValueError("the product is not built over the learner's structure and automaton")
        key = self.keys_of(product)
        local = np.where(key >= 0, np.asarray(rows)[np.maximum(key, 0)], 0)
        out: np.ndarray = product.choice_ptr[:-1] + local
        return out
