"""Exact probability of a given memoryless policy."""

from __future__ import annotations

import numpy as np
import pytest

from ltlrl.analysis import (
    max_probability,
    max_probability_product,
    policy_from_local,
    policy_probability,
    policy_probability_product,
    policy_state_probabilities,
    task_product,
)
from tests.analysis.models import EXAMPLE1_TASK, example1, lottery_chain, risky_or_safe


def test_lottery_chain_probability():
    m = lottery_chain()
    p = task_product(m, "G F a & G !b")
    pol = p.choice_ptr[:-1].copy()  # the only choice everywhere
    assert abs(policy_probability_product(p, pol) - 0.3) < 1e-12
    assert abs(max_probability(m, "G F a & G !b").pmax - 0.3) < 1e-12
    only = task_product(m, "F a").choice_ptr[:-1].copy()
    assert abs(policy_probability(m, "F a", only) - 0.3) < 1e-12


def test_risky_and_safe_policies():
    m = risky_or_safe(p_risky=0.8)
    p = task_product(m, "G F g")
    x0 = int(p.init_states[0])
    local = np.zeros(p.num_states, dtype=np.int64)
    risky = policy_from_local(p, local)
    assert abs(policy_probability_product(p, risky) - 0.8) < 1e-12
    local[x0] = 1
    safe = policy_from_local(p, local)
    assert abs(policy_probability_product(p, safe) - 1.0) < 1e-12
    vals = policy_state_probabilities(p, safe)
    assert np.isnan(vals).sum() > 0  # R and D are not visited by the safe policy
    assert abs(vals[x0] - 1.0) < 1e-12


def test_unvisited_entries_are_not_read_and_bad_ones_are_refused():
    m = risky_or_safe()
    p = task_product(m, "G F g")
    x0 = int(p.init_states[0])
    pol = np.full(p.num_states, -1, dtype=np.int64)
    pol[x0] = p.choice_ptr[x0] + 1  # safe
    for x in range(p.num_states):
        if p.decode(x)[0] in ("W", "G2"):
            pol[x] = p.choice_ptr[x]
    assert abs(policy_probability_product(p, pol) - 1.0) < 1e-12
    pol[x0] = p.choice_ptr[x0]  # risky: now R and D are visited with entry -1
    with pytest.raises(ValueError, match="not one of its choices"):
        policy_probability_product(p, pol)
    with pytest.raises(ValueError, match="one entry per product state"):
        policy_probability_product(p, pol[:-1])
    with pytest.raises(ValueError, match="outside"):
        policy_from_local(p, np.full(p.num_states, 7))


def test_example1_fixed_policies():
    m = example1()
    p = task_product(m, EXAMPLE1_TASK)
    # Always the first action: s0 -> s1 -> s0 -> ...: never r2.
    assert policy_probability_product(p, p.choice_ptr[:-1].copy()) == 0.0
    res = max_probability(m, EXAMPLE1_TASK)
    assert policy_probability(m, EXAMPLE1_TASK, res.strategy) == pytest.approx(1.0, abs=1e-12)


def _dense_chain(p, pol):
    """The chain of ``pol`` over all product states as a dense matrix (an independent
    construction: one row per state from its chosen choice's transitions)."""
    n = p.num_states
    P = np.zeros((n, n))
    for x in range(n):
        c = int(pol[x])
        for k in range(int(p.trans_ptr[c]), int(p.trans_ptr[c + 1])):
            P[x, int(p.trans_next[k])] += p.trans_prob[k]
    d0 = np.zeros(n)
    np.add.at(d0, p.init_states, p.init_probs)
    return P, d0


def _random_policy(p, rng):
    width = np.diff(p.choice_ptr)
    return p.choice_ptr[:-1] + (rng.random(p.num_states) * width).astype(np.int64)


def test_reach_and_visit_probability_match_dense_iteration():
    from ltlrl.analysis import policy_reach_probability, policy_visit_probability
    from tests.random_models import random_plmdp, random_task

    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(60):
        m = random_plmdp(rng)
        p = task_product(m, random_task(rng))
        pol = _random_policy(p, rng)
        P, d0 = _dense_chain(p, pol)
        target_s = rng.choice(m.num_states, size=max(1, m.num_states // 4), replace=False)
        hit = np.isin(p.state_s, target_s) & (p.state_s >= 0)
        # Probability to reach `hit` within k steps, k large: iterate v = 1_hit + 1_¬hit·Pv.
        v = hit.astype(float)
        for _ in range(3000):
            v = np.where(hit, 1.0, P @ v)
        expect = float(d0 @ v)
        assert policy_visit_probability(p, pol, target_s) == pytest.approx(expect, abs=1e-6)
        if p.sink >= 0:
            w = np.zeros(p.num_states)
            w[p.sink] = 1.0
            sink = np.zeros(p.num_states, dtype=bool)
            sink[p.sink] = True
            for _ in range(3000):
                w = np.where(sink, 1.0, P @ w)
            got = policy_reach_probability(p, pol, [p.sink])
            assert got == pytest.approx(float(d0 @ w), abs=1e-6)
            # Satisfaction and a finite violation are disjoint events.
            assert got + policy_probability_product(p, pol) <= 1.0 + 1e-9
            checked += 1
    assert checked >= 10


def test_flow_counts_expected_moves():
    from ltlrl.analysis import policy_flow
    from tests.random_models import random_plmdp, random_task

    m = example1()
    p = task_product(m, EXAMPLE1_TASK)
    pol = max_probability(m, EXAMPLE1_TASK).strategy
    flow = policy_flow(p, pol, 50)
    # No jumps and no sink on example 1: every step is one move, of mass 1.
    assert flow.sum() == pytest.approx(50.0, abs=1e-9)
    assert (flow >= 0).all()
    rng = np.random.default_rng(3)
    for _ in range(30):
        m = random_plmdp(rng)
        p = task_product(m, random_task(rng))
        pol = _random_policy(p, rng)
        P, d = _dense_chain(p, pol)
        steps = int(rng.integers(1, 12))
        expect = np.zeros((m.num_states, m.num_states))
        for _ in range(steps):  # distribution over product states, step by step
            for x in np.nonzero(d)[0]:
                c = int(pol[x])
                if p.choice_action[c] < 0:
                    continue
                for y in np.nonzero(P[x])[0]:
                    if y != p.sink:
                        expect[p.state_s[x], p.state_s[y]] += d[x] * P[x, y]
            d = d @ P
            if p.sink >= 0:
                d[p.sink] = 0.0
        assert np.allclose(policy_flow(p, pol, steps), expect, atol=1e-9)


@pytest.mark.parametrize("name", ["case1", "case2", "office"])
def test_policy_mdp_choices_are_the_choices_taken_where_the_policy_goes(name):
    """Against a walk of the product by hand: every visited state's chosen product
    choice, named by its MDP state and action."""
    import ltlrl
    from ltlrl.analysis import policy_mdp_choices
    from ltlrl.analysis.tasks import task_automaton
    from ltlrl.product import build_product

    model = ltlrl.load_model(name)
    product = build_product(model, task_automaton(model.task))
    for policy in (
        np.asarray(max_probability_product(product).strategy),
        product.choice_ptr[:-1]
        + (np.arange(product.num_states) % 2) * (np.diff(product.choice_ptr) > 1),
    ):
        seen, todo, want = set(), list(product.init_states), set()
        while todo:
            x = int(todo.pop())
            if x in seen:
                continue
            seen.add(x)
            c = int(policy[x])
            if product.choice_action[c] >= 0:
                s = int(product.state_s[x])
                a = int(product.choice_action[c])
                (k,) = [
                    k
                    for k in range(model.choice_ptr[s], model.choice_ptr[s + 1])
                    if model.choice_action[k] == a
                ]
                want.add(k)
            todo += [
                int(y) for y in product.trans_next[product.trans_ptr[c] : product.trans_ptr[c + 1]]
            ]
        assert policy_mdp_choices(product, policy).tolist() == sorted(want)


def test_chain_reach_is_exactly_one_where_no_zero_state_comes_first():
    """A slow chain (each state stays with 0.999, else moves on) ends at the good state:
    every state reaches it almost surely, and gets exactly 1.0 (a sparse solve gives
    about 1 - 1e-9 there), also when good is not absorbing; a branch into a dead end
    gets its exact share."""
    from scipy.sparse import csr_matrix

    from ltlrl.analysis.policy import _chain_reach

    n = 60
    rows, cols, probs = [], [], []
    for i in range(n):
        rows += [i, i]
        cols += [i, i + 1]
        probs += [0.999, 0.001]
    rows += [n, n + 1, n + 2, n + 2, n + 2]  # good n goes on to n + 1 (a dead end)
    cols += [n + 1, n + 1, n + 2, 0, n + 1]
    probs += [1.0, 1.0, 0.5, 0.25, 0.25]  # n + 2: back to 0 with 1/4, dead with 1/4
    M = csr_matrix((probs, (rows, cols)), shape=(n + 3, n + 3))
    good = np.zeros(n + 3, dtype=bool)
    good[n] = True
    val = _chain_reach(M, good)
    assert (val[: n + 1] == 1.0).all()
    assert val[n + 1] == 0.0
    assert val[n + 2] == pytest.approx(0.5, abs=1e-12)
