"""The paper's discounted objective: exact solution, and where γ_F → 1 stops helping."""

from __future__ import annotations

import numpy as np

from ltlrl.analysis import gamma_sweep, max_probability_product, reward_optimal, task_product
from tests.analysis.models import risky_or_safe
from tests.random_models import random_plmdp, random_task


def _u_risky(p, g):
    return g * p  # one non-accepting step, then the accepting loop is worth exactly 1


def _u_safe(q, g):
    w = q * g / (1 - (1 - q) * g)  # value of the waiting room W
    return g * w


def test_gamma_sweep_on_risky_or_safe():
    p_risky, q = 0.8, 0.01
    prod = task_product(risky_or_safe(p_risky, q), "G F g")
    assert abs(max_probability_product(prod).pmax - 1.0) < 1e-12
    gammas = [0.9, 0.99, 0.995, 0.999, 0.9999]
    sweep = gamma_sweep(prod, gammas, r_f=0.99)
    for pt in sweep:
        g = pt.gamma_f
        u = max(_u_risky(p_risky, g), _u_safe(q, g))
        assert abs(pt.u0 - u) < 1e-9, (g, pt.u0, u)
        want = 1.0 if _u_safe(q, g) > _u_risky(p_risky, g) else p_risky
        assert abs(pt.probability - want) < 1e-9, (g, pt.probability)
    probs = [pt.probability for pt in sweep]
    assert probs[:2] == [p_risky, p_risky]  # short-sighted: the quick risky loop
    assert abs(probs[-1] - 1.0) < 1e-12  # γ_F = 0.9999 recovers Pmax


def test_values_solve_the_bellman_equation():
    rng = np.random.default_rng(20)
    for _ in range(30):
        props = ("a", "b", "c")[: int(rng.integers(2, 4))]
        m = random_plmdp(rng, props=props)
        p = task_product(m, random_task(rng, props))
        d = reward_optimal(p, r_f=0.99, gamma_f=0.999)
        R, G = p.rewards(0.99, 0.999)
        q = R + G * np.add.reduceat(p.trans_prob * d.values[p.trans_next], p.trans_ptr[:-1])
        best = np.maximum.reduceat(q, p.choice_ptr[:-1])
        np.testing.assert_allclose(d.values, best, atol=1e-9)
        np.testing.assert_allclose(q[d.policy], best, atol=1e-9)
        assert 0.0 <= d.probability <= max_probability_product(p).pmax + 1e-9
        assert -1e-12 <= d.u0 <= 1.0 + 1e-12
