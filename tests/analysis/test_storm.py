"""Pmax against Storm (an independent LTL model checker) on random PL-MDPs.

300 random models (2-15 states, 1-3 actions, random probabilistic labels over 2-3
propositions, a fixed initial label in one case of five) × random tasks (every LTL
operator; GF/FG/U/response mixtures, sometimes negated), plus 40 per-start-state checks;
about 5 s in all.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

pytest.importorskip("stormpy")
storm_oracle = pytest.importorskip("tests.storm_oracle")

from ltlrl.analysis import (  # noqa: E402
    max_probability,
    max_probability_each_state,
    policy_probability_product,
)
from ltlrl.automata import translate  # noqa: E402
from tests.random_models import random_plmdp, random_task  # noqa: E402

TOL = 1e-6


def _case(rng):
    props = ("a", "b", "c")[: int(rng.integers(2, 4))]
    m = random_plmdp(rng, props=props)
    if rng.random() < 0.2:
        m = dataclasses.replace(m, initial_label=int(rng.integers(1 << len(props))))
    return m, random_task(rng, props)


@pytest.mark.parametrize("seed", range(6))
def test_pmax_agrees_with_storm(seed):
    rng = np.random.default_rng(1000 + seed)
    strictly_between = 0
    for _ in range(50):
        m, f = _case(rng)
        res = max_probability(m, translate(f))
        want = storm_oracle.storm_pmax(m, f)
        assert abs(res.pmax - want) < TOL, (str(f), res.pmax, want)
        got = policy_probability_product(res.product, res.strategy)
        assert abs(got - want) < TOL, (str(f), got, want)
        strictly_between += 1e-6 < want < 1 - 1e-6
    assert strictly_between >= 5  # the cases are not all trivial


def test_pmax_of_every_start_state_agrees_with_storm():
    rng = np.random.default_rng(2000)
    for _ in range(40):
        m, f = _case(rng)
        m = dataclasses.replace(m, initial_label=None)
        ours = max_probability_each_state(m, f)
        want = storm_oracle.storm_pmax_all(m, f)
        np.testing.assert_allclose(ours, want, atol=TOL, err_msg=str(f))
