"""Exact probability of a given memoryless policy."""

from __future__ import annotations

import numpy as np
import pytest

from ltlrl.analysis import (
    max_probability,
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
