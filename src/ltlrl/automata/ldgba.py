"""The automaton value: ε-automata with transition-based generalized Büchi acceptance.

States are integers 0..n-1, letters are bitmasks over the ordered proposition list
``aps`` (bit i set iff ``aps[i]`` holds), edge guards are tuples of cubes
``(care, value)`` (a letter satisfies a cube iff ``letter & care == value``), and every
edge carries a set of acceptance marks ⊆ {0..K-1}. ε-jumps change the state without
reading a letter. An automaton made by :func:`ltlrl.translate` is limit-deterministic:
deterministic on the initial component Q_I, ε-jumps only from Q_I to the deterministic,
closed accepting component, marks only there. Automata read from HOA files may be
arbitrary; :meth:`LDGBA.is_limit_deterministic` says whether they keep that shape.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from functools import cached_property

from ltlrl.automata.scc import backward_reachable, strong_components
from ltlrl.logic.formula import Formula

Cube = tuple[int, int]
Guard = tuple[Cube, ...]


def guard_holds(guard: Guard, letter: int) -> bool:
    return any(letter & care == value for care, value in guard)


def cubes_of_assignments(letters: Iterable[int], care: int) -> Guard:
    """A small cover by cubes of a set of assignments to the APs in ``care``.

    Quine–McCluskey merging to prime implicants, then a greedy cover. Used only for
    readable guards; the edge semantics are exact either way.
    """
    minterms = {letter & care for letter in letters}
    if not minterms:
        return ()
    n_care = care.bit_count()
    if len(minterms) == 1 << n_care:
        return ((0, 0),)
    cubes = {(care, m) for m in minterms}
    primes: set[Cube] = set()
    while cubes:
        merged: set[Cube] = set()
        used: set[Cube] = set()
        by_care: dict[int, list[int]] = {}
        for c, v in cubes:
            by_care.setdefault(c, []).append(v)
        for c, values in by_care.items():
            vs = set(values)
            for v in values:
                bits = c
                while bits:
                    b = bits & -bits
                    bits ^= b
                    if not v & b and (v | b) in vs:
                        merged.add((c & ~b, v))
                        used.add((c, v))
                        used.add((c, v | b))
        primes |= cubes - used
        cubes = merged
    # Greedy cover of the minterms by primes.
    remaining = set(minterms)
    chosen = []
    plist = sorted(primes, key=lambda p: (-(care & ~p[0]).bit_count(), p))
    while remaining:
        best = max(plist, key=lambda p: sum(1 for m in remaining if m & p[0] == p[1]))
        chosen.append(best)
        remaining = {m for m in remaining if m & best[0] != best[1]}
    return tuple(sorted(chosen))


def _overlap(g1: Guard, g2: Guard) -> bool:
    """Some letter satisfies both guards."""
    return any(v1 & c1 & c2 == v2 & c1 & c2 for c1, v1 in g1 for c2, v2 in g2)


@dataclass(frozen=True)
class Edge:
    """A letter edge: taken on letters satisfying ``guard``; carries ``marks``."""

    guard: Guard
    target: int
    marks: frozenset[int] = frozenset()


@dataclass(frozen=True, eq=False)
class LDGBA:
    """An ε-automaton with transition-based generalized Büchi acceptance (K sets)."""

    aps: tuple[str, ...]
    edges: tuple[tuple[Edge, ...], ...]
    epsilon: tuple[tuple[int, ...], ...] = field(repr=False)
    acceptance_sets: int
    initial: int = 0
    initial_component: frozenset[int] = frozenset()
    names: tuple[str, ...] = ()
    formula: Formula | None = None

    def __post_init__(self):
        n = len(self.edges)
        if n == 0:
            raise ValueError("an automaton needs at least one state")
        if len(self.epsilon) != n:
            raise ValueError("epsilon must list the jumps of every state")
        if self.acceptance_sets < 1:
            raise ValueError("acceptance needs at least one set (K >= 1)")
        if not 0 <= self.initial < n:
            raise ValueError("initial state out of range")
        for q, row in enumerate(self.edges):
            for e in row:
                if not 0 <= e.target < n:
                    raise ValueError(f"state {q}: edge to unknown state {e.target}")
                if any(not 0 <= m < self.acceptance_sets for m in e.marks):
                    raise ValueError(f"state {q}: mark outside 0..K-1")
        for q, js in enumerate(self.epsilon):
            if any(not 0 <= t < n for t in js):
                raise ValueError(f"state {q}: jump to unknown state")

    # -- basic queries ----------------------------------------------------------------
    @property
    def num_states(self) -> int:
        return len(self.edges)

    @property
    def states(self) -> range:
        return range(len(self.edges))

    @property
    def jump_count(self) -> int:
        return sum(len(j) for j in self.epsilon)

    def letter(self, props: Iterable[str]) -> int:
        """The letter (bitmask) of a set of proposition names; unknown names are ignored."""
        index = self._ap_index
        out = 0
        for p in props:
            i = index.get(p)
            if i is not None:
                out |= 1 << i
        return out

    @cached_property
    def _ap_index(self) -> dict[str, int]:
        return {a: i for i, a in enumerate(self.aps)}

    def successors(self, q: int, letter: int) -> list[tuple[int, frozenset[int]]]:
        """Every (q', marks) with an edge from q on ``letter``."""
        return [(e.target, e.marks) for e in self.edges[q] if guard_holds(e.guard, letter)]

    def successor(self, q: int, letter: int) -> tuple[int, frozenset[int]] | None:
        """The unique (q', marks) on ``letter``, or None (the implicit rejecting sink)."""
        for e in self.edges[q]:
            if guard_holds(e.guard, letter):
                return e.target, e.marks
        return None

    def jumps(self, q: int) -> tuple[int, ...]:
        """The ε-jump targets of q (empty outside the initial component)."""
        return self.epsilon[q]

    # -- structure -----------------------------------------------------------------
    def is_deterministic_state(self, q: int) -> bool:
        """No two edges of q share a letter."""
        row = self.edges[q]
        return not any(
            _overlap(row[i].guard, row[j].guard)
            for i in range(len(row))
            for j in range(i + 1, len(row))
        )

    def is_limit_deterministic(self) -> bool:
        """Whether products with MDPs keep the maximum probability (a suitable LDBA).

        Holds when the states split into Q_I and Q_D with: Q_D closed under edges and
        jumps, every Q_D state deterministic without jumps, marks only on Q_D edges,
        Q_I deterministic on letters, and every state reaching an accepting SCC
        lying in Q_D. Jumps from Q_I become the agent's choices in the product.
        """
        marked = {q for q in self.states if any(e.marks for e in self.edges[q])}
        reach_nd = self.nondeterministic_part()
        q_d = set(self.states) - reach_nd
        # Every state of an accepting SCC must be in Q_D; marks outside Q_D may only sit
        # in SCCs that can never be accepting (they are then irrelevant).
        labels, ok = self._accepting_sccs()
        for q in self.states:
            if ok[labels[q]] and q not in q_d:
                return False
        for q in marked - q_d:
            if ok[labels[q]]:
                return False
        # Outside Q_D a letter may offer a choice of Q_D targets (like a jump taken
        # after reading it), but at most one way to stay outside Q_D.
        for q in reach_nd:
            row = [e for e in self.edges[q] if e.target not in q_d]
            for i in range(len(row)):
                for j in range(i + 1, len(row)):
                    if row[i].target != row[j].target and _overlap(row[i].guard, row[j].guard):
                        return False
        return True

    def nondeterministic_part(self) -> frozenset[int]:
        """States from which a state with ε-jumps or letter nondeterminism is reachable:
        the complement of the deterministic accepting part Q_D."""
        rows, cols = self._graph()
        seeds = [bool(self.epsilon[q]) or not self.is_deterministic_state(q) for q in self.states]
        found = backward_reachable(self.num_states, rows, cols, seeds)
        return frozenset(q for q in self.states if found[q])

    def _graph(self) -> tuple[list[int], list[int]]:
        """Edges q -> t over letters and ε-jumps, as two parallel lists."""
        rows: list[int] = []
        cols: list[int] = []
        for q in self.states:
            for t in [e.target for e in self.edges[q]] + list(self.epsilon[q]):
                rows.append(q)
                cols.append(t)
        return rows, cols

    def _accepting_sccs(self):
        n = self.num_states
        rows, cols = self._graph()
        labels = strong_components(n, rows, cols)
        full = (1 << self.acceptance_sets) - 1
        k = max(labels, default=-1) + 1
        cover = [0] * k
        has_edge = [False] * k
        for q in self.states:
            for e in self.edges[q]:
                if labels[q] == labels[e.target]:
                    has_edge[labels[q]] = True
                    for m in e.marks:
                        cover[labels[q]] |= 1 << m
        ok = [h and c == full for h, c in zip(has_edge, cover)]
        return labels, ok

    # -- words ------------------------------------------------------------------------
    def accepts_lasso(
        self, prefix: Sequence[Iterable[str]], cycle: Sequence[Iterable[str]]
    ) -> bool:
        """Whether the word prefix · cycle^ω (sets of proposition names) is accepted.

        Explores the graph of (state, position) pairs; the word is accepted iff a
        reachable SCC has an internal letter edge and internal marks covering all K sets.
        """
        if not cycle:
            raise ValueError("a lasso needs a non-empty cycle")
        word = [self.letter(s) for s in list(prefix) + list(cycle)]
        m = len(word)
        nxt = list(range(1, m)) + [len(prefix)]
        index: dict[tuple[int, int], int] = {}
        nodes: list[tuple[int, int]] = []
        rows: list[int] = []
        cols: list[int] = []
        marks: list[int] = []
        letter_edge: list[bool] = []

        def node(q, p):
            i = index.get((q, p))
            if i is None:
                i = len(nodes)
                index[(q, p)] = i
                nodes.append((q, p))
            return i

        node(self.initial, 0)
        i = 0
        while i < len(nodes):
            q, p = nodes[i]
            for t, mk in self.successors(q, word[p]):
                rows.append(i)
                cols.append(node(t, nxt[p]))
                marks.append(sum(1 << x for x in mk))
                letter_edge.append(True)
            for t in self.epsilon[q]:
                rows.append(i)
                cols.append(node(t, p))
                marks.append(0)
                letter_edge.append(False)
            i += 1
        n = len(nodes)
        labels = strong_components(n, rows, cols)
        full = (1 << self.acceptance_sets) - 1
        cover: dict[int, int] = {}
        for r, c, bits, le in zip(rows, cols, marks, letter_edge):
            if labels[r] == labels[c]:
                lab = int(labels[r])
                if le:
                    cover[lab] = cover.get(lab, 0) | bits | (1 << 62)
                else:
                    cover[lab] = cover.get(lab, 0) | bits
        need = full | (1 << 62)
        return any(v & need == need for v in cover.values())

    # -- summaries and renderings -----------------------------------------------------
    def eps_free_states(self) -> int:
        """States of the ε-free automaton (Owl's convention), dead states removed.

        Each jump q → p is replaced by q's copies of p's letter edges; states then
        reachable only through jumps disappear.
        """
        seen = {self.initial}
        order = [self.initial]
        i = 0
        while i < len(order):
            q = order[i]
            i += 1
            targets = [e.target for e in self.edges[q]]
            for p in self.epsilon[q]:
                targets.extend(e.target for e in self.edges[p])
            for t in targets:
                if t not in seen:
                    seen.add(t)
                    order.append(t)
        labels, ok = self._accepting_sccs()
        live = self._live(labels, ok)
        return sum(1 for q in order if live[q])

    def _live(self, labels, ok) -> list[bool]:
        rows, cols = self._graph()
        seeds = [bool(ok[labels[q]]) for q in self.states]
        return backward_reachable(self.num_states, rows, cols, seeds)

    def stats(self) -> dict[str, int]:
        """Sizes, as printed by ``ltlrl translate --json``."""
        return {
            "states": self.num_states,
            "initial_states": len(self.initial_component),
            "jumps": self.jump_count,
            "acceptance_sets": self.acceptance_sets,
            "eps_free_states": self.eps_free_states(),
        }
