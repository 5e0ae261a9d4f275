"""Monte-Carlo estimates of the finite-horizon proxy against exact probabilities."""

from __future__ import annotations

import numpy as np
import pytest

from ltlrl.analysis import (
    max_probability_product,
    monte_carlo_probability,
    task_product,
    wilson_interval,
)
from tests.analysis.models import EXAMPLE1_TASK, example1, lottery_chain


def test_wilson_interval():
    lo, hi = wilson_interval(50, 100, 0.95)
    assert lo == pytest.approx(0.40383, abs=1e-4) and hi == pytest.approx(0.59617, abs=1e-4)
    assert wilson_interval(0, 10)[0] == pytest.approx(0.0, abs=1e-12)
    assert wilson_interval(10, 10)[1] == pytest.approx(1.0, abs=1e-12)


def test_interval_contains_the_exact_probability_where_the_proxy_is_exact():
    """The lottery chain settles after two steps in an accepting loop (0.3), the sink
    (0.2) or a dead loop (0.5), so the proxy equals the LTL probability."""
    p = task_product(lottery_chain(), "G F a & G !b")
    res = max_probability_product(p)
    assert abs(res.pmax - 0.3) < 1e-12
    assert p.sink >= 0
    mc = monte_carlo_probability(p, res.strategy, episodes=10_000, horizon=1000, seed=3)
    assert mc.episodes == 10_000 and mc.horizon == 1000
    assert mc.contains(0.3), mc
    assert abs(mc.estimate - 0.3) < 0.02
    again = monte_carlo_probability(p, res.strategy, episodes=10_000, horizon=1000, seed=3)
    assert again.successes == mc.successes  # seeded


def test_example1_optimal_strategy_always_succeeds():
    p = task_product(example1(), EXAMPLE1_TASK)
    res = max_probability_product(p)
    mc = monte_carlo_probability(p, res.strategy, episodes=2000, horizon=40, seed=0)
    assert mc.successes == 2000
    first = monte_carlo_probability(p, p.choice_ptr[:-1].copy(), episodes=100, horizon=40)
    assert first.successes == 0  # never visits s2


def test_bad_arguments():
    p = task_product(example1(), EXAMPLE1_TASK)
    with pytest.raises(ValueError):
        monte_carlo_probability(p, np.zeros(3, dtype=np.int64), episodes=10, horizon=10)
    with pytest.raises(ValueError):
        monte_carlo_probability(p, p.choice_ptr[:-1], episodes=0, horizon=10)
