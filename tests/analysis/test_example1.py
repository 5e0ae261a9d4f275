"""The paper's Example 1: why the frontier is needed (PAPER.md)."""

from __future__ import annotations

import itertools

import numpy as np

from ltlrl.analysis import (
    max_probability,
    maximal_end_components,
    policy_probability,
    policy_probability_product,
    reward_optimal,
    task_product,
)
from tests.analysis.models import EXAMPLE1_TASK, example1


def all_policies(product):
    """Every memoryless deterministic policy (global choice indices)."""
    ranges = [
        range(int(product.choice_ptr[x]), int(product.choice_ptr[x + 1]))
        for x in range(product.num_states)
    ]
    for combo in itertools.product(*ranges):
        yield np.array(combo, dtype=np.int64)


def test_pmax_is_one_on_the_ep_mdp():
    res = max_probability(example1(), EXAMPLE1_TASK)
    assert res.product.num_states == 9
    assert abs(res.pmax - 1.0) < 1e-12
    assert np.allclose(res.values, 1.0)
    assert res.mec_count == 1
    assert res.accepting_mec_states.sum() == 6
    np.testing.assert_allclose(res.per_mdp_state(), [1.0, 1.0, 1.0])


def test_optimal_strategy_is_memoryless_and_reaches_one():
    m = example1()
    res = max_probability(m, EXAMPLE1_TASK)
    assert abs(policy_probability(m, EXAMPLE1_TASK, res.strategy) - 1.0) < 1e-12
    # The run it induces (the model is deterministic) visits s1 and s2 in turn forever.
    p = res.product
    x = int(p.init_states[0])
    names = []
    for _ in range(12):
        names.append(p.decode(x)[0])
        c = int(res.strategy[x])
        x = int(p.trans_next[p.trans_ptr[c]])
    assert names[4:] == ["s0", "s1", "s0", "s2"] * 2 or names[4:] == ["s0", "s2", "s0", "s1"] * 2


def test_plain_product_memoryless_policies_all_fail():
    m = example1()
    plain = task_product(m, EXAMPLE1_TASK, frontier=False)
    assert plain.num_states == 3
    probs = [policy_probability_product(plain, pol) for pol in all_policies(plain)]
    assert len(probs) == 8
    assert max(probs) == 0.0
    # With memory the plain product still allows probability 1 (same Pmax).
    assert abs(max_probability(m, EXAMPLE1_TASK, frontier=False).pmax - 1.0) < 1e-12
    mecs = maximal_end_components(plain)
    assert len(mecs) == 1 and mecs[0].accepting and len(mecs[0]) == 3


def test_ep_mdp_has_a_memoryless_policy_with_probability_one():
    p = task_product(example1(), EXAMPLE1_TASK)
    probs = np.array([policy_probability_product(p, pol) for pol in all_policies(p)])
    assert len(probs) == 2**9
    assert abs(probs.max() - 1.0) < 1e-12
    assert set(np.round(probs, 12)) <= {0.0, 1.0}
    assert (probs == 1.0).sum() > 0


def test_reward_optimal_policy_satisfies_the_task():
    p = task_product(example1(), EXAMPLE1_TASK)
    d = reward_optimal(p)
    assert abs(d.probability - 1.0) < 1e-12
    # Every second step is accepting (s1 and s2 alternate, s0 in between): U(x0) is the
    # value of rewards 1 - r_F on steps 2, 4, 6, ... with discounts γ_F on odd steps.
    r, g = 0.99, 0.9999
    u = g * (1 - r) / (1 - r * g)
    assert abs(d.u0 - u) < 1e-9
