"""Exact Pmax and the optimal strategy: paper values, exhaustive search, random models."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from ltlrl.analysis import (
    max_probability,
    max_probability_each_state,
    max_probability_product,
    policy_probability_product,
    task_product,
)
from ltlrl.automata import translate
from ltlrl.logic import formula as fm
from ltlrl.product import build_product
from tests.analysis.models import CASE1_PMAX, CASE1_TASK, case1
from tests.random_models import random_chain, random_plmdp, random_task


def test_case1_pmax_per_start_cell():
    m = case1()
    values = max_probability_each_state(m, CASE1_TASK)
    grid = np.full((5, 4), np.nan)
    grid[m.grid.cell_row, m.grid.cell_col] = values
    np.testing.assert_allclose(grid, CASE1_PMAX, atol=1e-9)
    res = max_probability(m, CASE1_TASK)
    assert abs(res.pmax - 1.0) < 1e-9
    assert abs(policy_probability_product(res.product, res.strategy) - 1.0) < 1e-9


def test_case1_strategy_from_the_09_cell():
    """From (1,2) (0.9) the best move is one that slips into a u cell with 0.1."""
    m = case1()
    values = max_probability_each_state(m, CASE1_TASK)
    s12 = m.state_names.index("r1c2")
    assert abs(values[s12] - 0.9) < 1e-12
    m12 = dataclasses.replace(m, initial=s12)
    res = max_probability(m12, CASE1_TASK)
    assert abs(res.pmax - 0.9) < 1e-12
    assert abs(policy_probability_product(res.product, res.strategy) - 0.9) < 1e-12


def _cases(seed: int, count: int, **kw):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        props = ("a", "b", "c")[: int(rng.integers(2, 4))]
        m = random_plmdp(rng, props=props, **kw)
        yield rng, m, random_task(rng, props)


def test_strategy_achieves_pmax_and_random_policies_do_not_beat_it():
    for rng, m, f in _cases(1, 80):
        aut = translate(f)
        res = max_probability(m, aut)
        p = res.product
        assert 0.0 <= res.pmax <= 1.0
        got = policy_probability_product(p, res.strategy)
        assert abs(got - res.pmax) < 1e-9, (str(f), got, res.pmax)
        for _ in range(5):
            pol = p.choice_ptr[:-1] + (rng.random(p.num_states) * np.diff(p.choice_ptr)).astype(int)
            assert policy_probability_product(p, pol) <= res.pmax + 1e-9


def test_pmax_equals_best_memoryless_policy_by_exhaustive_search():
    """On the EP-MDP a memoryless deterministic policy is optimal: the maximum over all
    of them, each evaluated exactly, equals Pmax."""
    checked = 0
    for _, m, f in _cases(2, 180, states=(2, 5), actions=(1, 2)):
        p = task_product(m, f)
        widths = np.diff(p.choice_ptr)
        if np.prod(widths.astype(float)) > 128:
            continue
        res = max_probability_product(p)
        ranges = [
            range(int(p.choice_ptr[x]), int(p.choice_ptr[x + 1])) for x in range(p.num_states)
        ]
        best = max(policy_probability_product(p, np.array(c)) for c in itertools.product(*ranges))
        assert abs(best - res.pmax) < 1e-9, (str(f), best, res.pmax)
        checked += 1
    assert checked >= 100


def test_frontier_and_plain_products_have_the_same_pmax():
    for _, m, f in _cases(3, 60):
        aut = translate(f)
        a = max_probability(m, aut).pmax
        b = max_probability(m, aut, frontier=False).pmax
        assert abs(a - b) < 1e-9, str(f)


def test_complement_on_markov_chains():
    """With one action per state there is no choice: P(φ) + P(¬φ) = 1."""
    rng = np.random.default_rng(4)
    for _ in range(80):
        props = ("a", "b", "c")[: int(rng.integers(2, 4))]
        m = random_chain(rng, props=props)
        f = random_task(rng, props)
        p1 = max_probability(m, f).pmax
        p0 = max_probability(m, fm.Not(f)).pmax
        assert abs(p1 + p0 - 1.0) < 1e-9, (str(f), p1, p0)


def test_per_mdp_state_agrees_with_each_state_products():
    for _, m, f in _cases(5, 40):
        aut = translate(f)
        res = max_probability(m, aut)
        each = max_probability_each_state(m, aut)
        local = res.per_mdp_state()
        known = ~np.isnan(local)
        assert known[m.initial]
        np.testing.assert_allclose(local[known], each[known], atol=1e-9)
        assert abs(each[m.initial] - res.pmax) < 1e-9
        assert not np.isnan(each).any()


def test_values_satisfy_the_bellman_equation():
    for _, m, f in _cases(6, 40):
        res = max_probability(m, f)
        p = res.product
        v = res.values
        q = np.add.reduceat(p.trans_prob * v[p.trans_next], p.trans_ptr[:-1])
        best = np.maximum.reduceat(q, p.choice_ptr[:-1])
        acc = res.accepting_mec_states
        np.testing.assert_allclose(v[~acc], best[~acc], atol=1e-9)
        assert np.allclose(v[acc], 1.0)


@pytest.mark.parametrize("task", ["true", "false", "G F a", "F G !a", "a U b"])
def test_trivial_and_simple_tasks_are_probabilities(task):
    rng = np.random.default_rng(7)
    m = random_plmdp(rng, props=("a", "b"))
    res = max_probability(m, task)
    assert 0.0 <= res.pmax <= 1.0
    if task == "true":
        assert res.pmax == 1.0
    if task == "false":
        assert res.pmax == 0.0


def test_an_unknown_proposition_raises_and_a_declared_never_true_one_does_not():
    """``max_probability(model, "G F T")`` on a model labelled t, u used to answer 0 as
    if ``T`` were merely false; the API now raises as the command line does."""
    from ltlrl.analysis import policy_probability
    from ltlrl.errors import UnknownPropositionError

    m = case1()
    for call in (
        lambda: max_probability(m, "G F T"),
        lambda: max_probability_each_state(m, "G F T & G !u"),
        lambda: task_product(m, "F zzz"),
        lambda: policy_probability(m, "G F T", np.zeros(1, dtype=np.int64)),
    ):
        with pytest.raises(UnknownPropositionError, match=r"mentions 'T'|mentions 'zzz'"):
            call()
    # A declared proposition that no state ever carries is allowed: it is just false.
    never = dataclasses.replace(m, props=(*m.props, "never"))
    assert max_probability(never, "G F never").pmax == 0.0
    assert max_probability(never, "G !never & " + CASE1_TASK).pmax == pytest.approx(
        max_probability(m, CASE1_TASK).pmax
    )


@pytest.mark.parametrize("seed", range(25))
def test_each_state_from_one_product_equals_one_product_per_start(seed):
    """max_probability_each_state builds one product holding every start (it used to
    build one per uncovered start: 148 products, 54 s on a 40 x 40 grid)."""
    rng = np.random.default_rng(7000 + seed)
    m = random_plmdp(rng)
    task = random_task(rng)
    each = max_probability_each_state(m, task)
    for s in range(m.num_states):
        alone = max_probability(dataclasses.replace(m, initial=s, initial_label=None), task)
        assert each[s] == pytest.approx(alone.pmax, abs=1e-8)


def test_product_with_starts_keeps_x0_and_holds_every_start():
    m = case1()
    aut = translate(CASE1_TASK)
    plain = task_product(m, aut)
    wide = build_product(m, aut, starts=np.arange(m.num_states))
    assert wide.num_states >= plain.num_states
    x0 = wide.init_states
    assert np.array_equal(wide.state_s[x0], plain.state_s[plain.init_states])
    assert np.array_equal(wide.init_probs, plain.init_probs)
    assert max_probability_product(wide).pmax == pytest.approx(
        max_probability_product(plain).pmax, abs=1e-12
    )
    fresh = (wide.state_q == aut.initial) & (wide.state_T == (1 << aut.acceptance_sets) - 1)
    assert set(wide.state_s[fresh & (wide.state_s >= 0)].tolist()) == set(range(m.num_states))


def test_path_weights_choose_among_the_value_one_choices():
    """Two moves reach the goal almost surely: ``sure`` at once, ``slippy`` after
    retries. The most likely path takes ``sure``; measured by weights that trust
    ``sure`` less (a planner's lower confidence bounds: few samples), ``slippy``. The
    values are the same either way."""
    from tests.analysis.models import plmdp

    m = plmdp(
        ["s", "g"],
        ["sure", "slippy", "stay"],
        0,
        [[(0, {1: 1.0}), (1, {1: 0.8, 0: 0.2})], [(2, {1: 1.0})]],
        [{0b0: 1.0}, {0b1: 1.0}],
        ["g"],
    )
    product = build_product(m, translate("F G g"))
    plain = max_probability_product(product, fast=False)
    x0 = int(product.init_states[0])
    action = {c: m.action_names[int(product.choice_action[c])] for c in range(product.num_choices)}
    assert action[int(plain.strategy[x0])] == "sure"
    owner = np.repeat(np.arange(product.num_choices), np.diff(product.trans_ptr))
    weights = product.trans_prob.copy()
    sure = np.array([action.get(int(c)) == "sure" for c in owner])
    weights[sure] = 0.3
    weighted = max_probability_product(product, fast=False, path_weights=weights)
    assert action[int(weighted.strategy[x0])] == "slippy"
    np.testing.assert_array_equal(weighted.values, plain.values)
    assert abs(policy_probability_product(product, weighted.strategy) - 1.0) < 1e-12
