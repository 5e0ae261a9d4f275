"""A 100 x 100 grid (the paper's case-2 map, each cell split 20 x 20): Pmax at scale.

No timing assertion (benchmarks/ measures speed); the test only checks the values.
"""

from __future__ import annotations

from ltlrl.analysis import max_probability, policy_probability_product
from tests.analysis.models import CASE2_TASK, case2


def test_case2_map_refined_to_100x100():
    m = case2(refine=20)
    assert m.num_states == 10_000
    res = max_probability(m, CASE2_TASK)
    assert res.product.num_states > 50_000
    assert abs(res.pmax - 1.0) < 1e-9
    assert abs(policy_probability_product(res.product, res.strategy) - 1.0) < 1e-9


def test_case2_map_small():
    m = case2()
    res = max_probability(m, CASE2_TASK)
    assert abs(res.pmax - 1.0) < 1e-9
    assert abs(policy_probability_product(res.product, res.strategy) - 1.0) < 1e-9
