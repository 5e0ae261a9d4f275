"""The EP-MDP construction against a direct, loop-by-loop reading of its definition."""

from __future__ import annotations

import random

import numpy as np
import pytest

from ltlrl import product as product_module
from ltlrl.automata import translate
from ltlrl.models.plmdp import PLMDP
from ltlrl.product import EPSILON, SINK, build_product


def make_plmdp(states, actions, initial, transitions, labels, props, initial_label=None):
    """PLMDP from Python lists: transitions[s] = [(action, [(s', p), ...]), ...],
    labels[s] = [(bitmask, p), ...]."""
    choice_ptr, choice_action, trans_ptr, trans_next, trans_prob = [0], [], [0], [], []
    for s in range(len(states)):
        for a, succ in transitions[s]:
            choice_action.append(a)
            for t, p in succ:
                trans_next.append(t)
                trans_prob.append(p)
            trans_ptr.append(len(trans_next))
        choice_ptr.append(len(choice_action))
    label_ptr, label_set, label_prob = [0], [], []
    for s in range(len(states)):
        for m, p in labels[s]:
            label_set.append(m)
            label_prob.append(p)
        label_ptr.append(len(label_set))
    model = PLMDP(
        tuple(states),
        tuple(actions),
        initial,
        np.array(choice_ptr),
        np.array(choice_action, dtype=np.int32),
        np.array(trans_ptr),
        np.array(trans_next, dtype=np.int32),
        np.array(trans_prob, dtype=float),
        tuple(props),
        np.array(label_ptr),
        np.array(label_set, dtype=np.int64),
        np.array(label_prob, dtype=float),
        initial_label=initial_label,
    )
    model.validate()
    return model


def example1() -> PLMDP:
    return make_plmdp(
        ["s0", "s1", "s2"],
        ["a01", "a02", "a10", "a11", "a20", "a22"],
        0,
        [
            [(0, [(1, 1.0)]), (1, [(2, 1.0)])],
            [(2, [(0, 1.0)]), (3, [(1, 1.0)])],
            [(4, [(0, 1.0)]), (5, [(2, 1.0)])],
        ],
        [[(1, 1.0)], [(2, 1.0)], [(4, 1.0)]],
        ["r0", "r1", "r2"],
    )


def random_plmdp(rng: random.Random, props=("a", "b", "c")) -> PLMDP:
    n = rng.randint(2, 7)
    n_act = rng.randint(1, 3)
    transitions = []
    for _ in range(n):
        row = []
        for a in range(n_act):
            if rng.random() < 0.3 and a > 0:
                continue
            succ = rng.sample(range(n), rng.randint(1, min(3, n)))
            w = [rng.random() + 0.1 for _ in succ]
            total = sum(w)
            probs = [x / total for x in w]
            probs[-1] = 1.0 - sum(probs[:-1])
            row.append((a, sorted(zip(succ, probs))))
        transitions.append(row)
    labels = []
    for _ in range(n):
        masks = rng.sample(range(1 << len(props)), rng.randint(1, 3))
        w = [rng.random() + 0.1 for _ in masks]
        total = sum(w)
        probs = [x / total for x in w]
        probs[-1] = 1.0 - sum(probs[:-1])
        labels.append(list(zip(masks, probs)))
    return make_plmdp(
        [f"s{i}" for i in range(n)], [f"a{i}" for i in range(n_act)], 0, transitions, labels, props
    )


def reference_product(model: PLMDP, aut, frontier=True):
    """Reachable product by explicit search: state -> list of (choice, {succ: prob}, acc)."""
    K = aut.acceptance_sets
    full = (1 << K) - 1

    def letter(mask):
        return aut.letter(model.label_names(mask))

    start = []
    for m, p in zip(*model.labels(model.initial)):
        start.append(((model.initial, int(m), aut.initial, full if frontier else 0), p))
    graph = {}
    stack = [x for x, _ in start]
    while stack:
        x = stack.pop()
        if x in graph:
            continue
        if x == "sink":
            graph[x] = [("sink", {"sink": 1.0}, False)]
            continue
        s, l, q, T = x
        rows = []
        succ = aut.successor(q, letter(l))
        for c in model.choices(s):
            name = model.action_names[model.choice_action[c]]
            if succ is None:
                rows.append((name, {"sink": 1.0}, False))
                stack.append("sink")
                continue
            q2, marks = succ
            M = sum(1 << i for i in marks)
            if frontier:
                acc = bool(M & T)
                T2 = T & ~M if acc else T
                if acc and T2 == 0:
                    T2 = (full & ~M) or full
            else:
                acc, T2 = M == full, 0
            dist = {}
            for t, p in zip(*model.successors(c)):
                for m, pl in zip(*model.labels(int(t))):
                    y = (int(t), int(m), q2, T2)
                    dist[y] = dist.get(y, 0.0) + p * pl
                    stack.append(y)
            rows.append((name, dist, acc))
        for p in aut.jumps(q):
            y = (s, l, p, T)
            rows.append((f"eps->{p}", {y: 1.0}, False))
            stack.append(y)
        graph[x] = rows
    return dict(start), graph


def as_reference(prod):
    """The same shape from an EPMDP."""

    def key(x):
        if x == prod.sink:
            return "sink"
        return (
            int(prod.state_s[x]),
            int(prod.state_label[x]),
            int(prod.state_q[x]),
            int(prod.state_T[x]),
        )

    graph = {}
    for x in range(prod.num_states):
        rows = []
        for c in range(prod.choice_ptr[x], prod.choice_ptr[x + 1]):
            dist = {}
            for i in range(prod.trans_ptr[c], prod.trans_ptr[c + 1]):
                y = key(int(prod.trans_next[i]))
                dist[y] = dist.get(y, 0.0) + float(prod.trans_prob[i])
            rows.append((prod.choice_name(c), dist, bool(prod.choice_accepting[c])))
        graph[key(x)] = rows
    start = {}
    for x, p in zip(prod.init_states, prod.init_probs):
        start[key(int(x))] = start.get(key(int(x)), 0.0) + float(p)
    return start, graph


def assert_same(ref, ours):
    (s1, g1), (s2, g2) = ref, ours
    assert s1.keys() == s2.keys()
    for k in s1:
        assert s1[k] == pytest.approx(s2[k])
    assert g1.keys() == g2.keys()
    for x in g1:
        r1 = sorted(g1[x], key=lambda r: r[0])
        r2 = sorted(g2[x], key=lambda r: r[0])
        assert [r[0] for r in r1] == [r[0] for r in r2], x
        for (n1, d1, a1), (_n2, d2, a2) in zip(r1, r2):
            assert a1 == a2, (x, n1)
            assert d1.keys() == d2.keys(), (x, n1)
            for y in d1:
                assert d1[y] == pytest.approx(d2[y], abs=1e-12)


def test_example1_frontier_semantics():
    model = example1()
    prod = build_product(model, translate("G F r1 & G F r2"))
    # 3 MDP states × 3 non-empty frontiers reachable = 9 (no jumps, no sink).
    assert prod.num_states == 9 and prod.sink == -1
    x0 = int(prod.init_states[0])
    assert prod.decode(x0) == ("s0", frozenset({"r0"}), 0, frozenset({0, 1}))
    # From s1 with the full frontier, reading r1 is accepting and removes set 0.
    x1 = next(
        x for x in range(9) if prod.decode(x) == ("s1", frozenset({"r1"}), 0, frozenset({0, 1}))
    )
    c = int(prod.choice_ptr[x1])
    assert prod.choice_accepting[c]
    y = int(prod.trans_next[prod.trans_ptr[c]])
    assert prod.decode(y)[3] == frozenset({1})
    # a10 leads to s0 with frontier {1}; reading r0 there is not accepting.
    assert prod.decode(y) == ("s0", frozenset({"r0"}), 0, frozenset({1}))
    assert not prod.choice_accepting[prod.choice_ptr[y]]
    plain = build_product(model, translate("G F r1 & G F r2"), frontier=False)
    assert plain.num_states == 3


def test_frontier_reset_uses_f_minus_m():
    """K = 3: an edge with marks {0, 1} at frontier {0} empties it; T' = F \\ M = {2}."""
    model = make_plmdp(
        ["s0", "s1"],
        ["go"],
        0,
        [[(0, [(1, 1.0)])], [(0, [(0, 1.0)])]],
        [[(0b011, 1.0)], [(0b100, 1.0)]],
        ["a", "b", "c"],
    )
    prod = build_product(model, translate("G F a & G F b & G F c"))
    seen = {prod.decode(x)[3] for x in range(prod.num_states)}
    assert frozenset({2}) in seen
    for x in range(prod.num_states):
        s, label, _, T = prod.decode(x)
        c = int(prod.choice_ptr[x])
        y = int(prod.trans_next[prod.trans_ptr[c]])
        if s == "s0" and T == frozenset({0}):
            assert prod.choice_accepting[c] and prod.decode(y)[3] == frozenset({2})
        if s == "s0" and T == frozenset({0, 1, 2}):
            assert prod.choice_accepting[c] and prod.decode(y)[3] == frozenset({2})


@pytest.mark.parametrize("hashed", [False, True])
@pytest.mark.parametrize("seed", range(40))
def test_random_products_match_reference(seed, hashed, monkeypatch):
    """Against the reference construction, with the key -> index map as a plain array
    over the key space (small models) and as the hash table that large key spaces get."""
    if hashed:
        monkeypatch.setattr(product_module, "_dense_limit", lambda model: 0)
    rng = random.Random(seed)
    model = random_plmdp(rng)
    task = rng.choice(
        [
            "G F a & G F b",
            "F G a & G !c",
            "G(a -> F b)",
            "a U b",
            "G F a & G F b & G F c & G !(a & b & c)",
            "FG(a U b) | GF c",
            "G(b -> X(!b U c)) & G F a",
            "X X a",
            "F a & F G !b",
        ]
    )
    aut = translate(task)
    for frontier in (True, False):
        prod = build_product(model, aut, frontier=frontier)
        assert_same(reference_product(model, aut, frontier), as_reference(prod))
        # Every choice's probabilities sum to 1 and every state has a choice.
        sums = np.add.reduceat(prod.trans_prob, prod.trans_ptr[:-1])
        assert np.allclose(sums, 1.0)
        assert (np.diff(prod.choice_ptr) >= 1).all()


def test_sink_and_epsilon_actions():
    model = make_plmdp(
        ["s0", "s1"],
        ["stay", "go"],
        0,
        [[(0, [(0, 1.0)]), (1, [(1, 1.0)])], [(0, [(1, 1.0)])]],
        [[(0b01, 0.5), (0b11, 0.5)], [(0b10, 1.0)]],
        ["a", "b"],
    )
    prod = build_product(model, translate("F G a & G !b"))
    assert prod.sink >= 0
    assert (prod.choice_action == EPSILON).any()
    c = int(prod.choice_ptr[prod.sink])
    assert prod.choice_action[c] == SINK and prod.trans_next[prod.trans_ptr[c]] == prod.sink
    assert sorted(prod.init_probs.tolist()) == [0.5, 0.5]


def test_fixed_initial_label():
    model = make_plmdp(
        ["s0"],
        ["stay"],
        0,
        [[(0, [(0, 1.0)])]],
        [[(0b01, 0.5), (0b00, 0.5)]],
        ["a"],
        initial_label=0b01,
    )
    prod = build_product(model, translate("a"))
    assert len(prod.init_states) == 1 and prod.init_probs[0] == 1.0
    assert prod.decode(int(prod.init_states[0]))[1] == frozenset({"a"})


def test_rewards_follow_the_paper():
    prod = build_product(example1(), translate("G F r1 & G F r2"))
    reward, gamma = prod.rewards(0.99, 0.9999)
    acc = prod.choice_accepting
    assert np.allclose(reward[acc], 0.01) and np.allclose(gamma[acc], 0.99)
    assert np.allclose(reward[~acc], 0.0) and np.allclose(gamma[~acc], 0.9999)
