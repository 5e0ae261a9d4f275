"""The Gymnasium view of the EP-MDP (``ltlrl.gym``)."""

from __future__ import annotations

import importlib
import warnings
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import ltlrl.gym
from ltlrl.analysis import max_probability_product, policy_from_local, policy_probability_product
from ltlrl.gym import ENV_ID, EPMDPEnv
from ltlrl.models import load_model
from ltlrl.product import SINK

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
EXAMPLE1 = EXAMPLES / "example1.json"
CASE1 = EXAMPLES / "case1.toml"


@pytest.fixture(scope="module")
def example1() -> EPMDPEnv:
    return EPMDPEnv(EXAMPLE1)


@pytest.fixture(scope="module")
def case1_model():
    return load_model(CASE1)


def _check(env: gymnasium.Env) -> None:
    # check_env samples from the unmasked action space. Only its warnings about render
    # modes without a spec are expected; anything else is a failure.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    unexpected = [str(w.message) for w in caught if "render modes" not in str(w.message)]
    assert not unexpected


@pytest.mark.parametrize("path", [EXAMPLE1, CASE1], ids=["example1", "case1"])
@pytest.mark.parametrize("invalid_action", ["raise", "wrap"])
def test_check_env_passes(path, invalid_action):
    # With "raise", check_env's unmasked samples happen to be valid on these two models
    # (x0 has the most choices and its own seeds are fixed); "wrap" makes every index
    # valid, so it passes on any model.
    _check(EPMDPEnv(path, invalid_action=invalid_action, render_mode="ansi"))


def test_registered_and_made_through_gymnasium():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        importlib.reload(ltlrl.gym)  # importing twice neither fails nor re-registers
        ltlrl.gym.register()
    assert not caught
    assert ENV_ID in gymnasium.registry
    env = gymnasium.make(ENV_ID, model=str(CASE1), render_mode="ansi")
    _check(env.unwrapped)  # with a spec, check_env also builds the "ansi" variant
    obs, info = env.reset(seed=3)
    assert obs == env.unwrapped.product.init_states[0]
    line = env.render()
    assert isinstance(line, str) and "\n" not in line and "r0c0" in line
    env.close()


def test_spaces_and_defaults(case1_model):
    env = EPMDPEnv(case1_model)
    p = env.product
    assert env.observation_space.n == p.num_states
    assert env.action_space.n == int(np.diff(p.choice_ptr).max()) == 6
    assert env.max_steps == case1_model.horizon == 100
    assert env.r_f == 0.99 and env.gamma_f == 0.9999
    # A task given explicitly, a built product, the plain product.
    assert EPMDPEnv(case1_model, "G !u", max_steps=7).max_steps == 7
    assert EPMDPEnv(p).product is p
    plain = EPMDPEnv(EXAMPLE1, frontier=False)
    assert not plain.product.frontier
    assert plain.observation_space.n < EPMDPEnv(EXAMPLE1).observation_space.n


def test_bad_arguments(case1_model):
    with pytest.raises(ValueError, match="r_f"):
        EPMDPEnv(case1_model, r_f=1.0)
    with pytest.raises(ValueError, match="max_steps"):
        EPMDPEnv(case1_model, max_steps=0)
    with pytest.raises(ValueError, match="invalid_action"):
        EPMDPEnv(case1_model, invalid_action="ignore")
    with pytest.raises(ValueError, match="render_mode"):
        EPMDPEnv(case1_model, render_mode="human")
    with pytest.raises(RuntimeError, match="reset"):
        EPMDPEnv(case1_model).step(0)


def _rollout(env: EPMDPEnv, seed: int, actions: list[int]) -> list[tuple]:
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, r, term, trunc, info = env.step(a % env.num_valid_actions())
        out.append((obs, r, term, trunc, info["choice"]))
        if term or trunc:
            break
    return out


def test_seeding_reproduces_trajectories(case1_model):
    env = EPMDPEnv(case1_model)
    # Moves only (no ε-jump, which would soon lead to the sink): long random walks.
    actions = list(np.random.default_rng(0).integers(0, 5, size=60))
    first = _rollout(env, 42, actions)
    assert len(first) > 5
    assert _rollout(env, 42, actions) == first
    assert _rollout(EPMDPEnv(case1_model), 42, actions) == first  # a fresh instance too
    # The slip makes case 1 random: other seeds give other trajectories.
    assert any(_rollout(env, s, actions) != first for s in range(1, 6))


def test_action_mask_matches_product_choices(case1_model):
    env = EPMDPEnv(case1_model)
    p = env.product
    n = env.action_space.n
    rng = np.random.default_rng(1)
    seen = set()
    for ep in range(20):
        obs, info = env.reset(seed=ep)
        while True:
            lo, hi = int(p.choice_ptr[obs]), int(p.choice_ptr[obs + 1])
            expected = np.zeros(n, dtype=np.int8)
            expected[: hi - lo] = 1
            assert info["action_mask"].dtype == np.int8
            np.testing.assert_array_equal(info["action_mask"], expected)
            np.testing.assert_array_equal(env.action_masks(), expected.astype(bool))
            assert info["action_names"] == [p.choice_name(c) for c in range(lo, hi)]
            assert info["state"] == p.decode(obs)
            seen.add(obs)
            a = int(rng.choice(np.flatnonzero(env.action_masks())))
            obs2, _, term, trunc, info = env.step(a)
            c = lo + a
            assert info["choice"] == c
            succ = p.trans_next[p.trans_ptr[c] : p.trans_ptr[c + 1]]
            assert obs2 in succ
            obs = obs2
            if term or trunc:
                break
    assert len(seen) > 10
    # The sink: one action, its self-loop.
    assert p.sink >= 0 and env.action_names(p.sink) == ["sink"]
    assert p.choice_action[p.choice_ptr[p.sink]] == SINK


def test_invalid_actions(case1_model):
    env = EPMDPEnv(case1_model)
    env.reset(seed=0)
    _, _, _, _, info = env.step(5)  # x0 has five moves and an ε-jump
    assert info["action_names"] == ["N", "S", "E", "W", "R"]
    with pytest.raises(ValueError, match=r"valid local actions are 0\.\.4"):
        env.step(5)
    with pytest.raises(ValueError, match="integer"):
        env.step(1.5)
    wrap = EPMDPEnv(case1_model, invalid_action="wrap")
    wrap.reset(seed=0)
    _, _, _, _, info = wrap.step(5)
    x = wrap.state
    _, _, _, _, info = wrap.step(5)  # wraps to local action 0 (N)
    assert info["choice"] == wrap.product.choice_ptr[x]
    with pytest.raises(ValueError):
        wrap.step(6)  # outside the action space is still refused


def test_rewards_and_discounts_follow_the_paper(example1):
    env = example1
    env.reset(seed=0)
    # Example 1: s0 -a01-> s1 -a10-> s0 -a02-> s2 -a20-> s0 -a01-> s1 -a11-> s1.
    # The automaton reads the label of the state left; reading r1 (then r2) is accepting
    # while its set is in the frontier; after both, T resets, so r1 counts again only
    # after r2; the self-loop on s1 re-reads r1 and is not accepting.
    steps = [env.step(a) for a in (0, 0, 1, 0, 0, 0, 1)]
    acc = [info["accepting"] for *_, info in steps]
    assert acc == [False, True, False, True, False, True, False]
    for _, r, term, trunc, info in steps:
        assert not term and not trunc
        if info["accepting"]:
            assert r == pytest.approx(0.01) and info["discount"] == pytest.approx(0.99)
        else:
            assert r == 0.0 and info["discount"] == pytest.approx(0.9999)
    # Other r_F, γ_F; the rewards agree with the product's table.
    env2 = EPMDPEnv(EXAMPLE1, r_f=0.9, gamma_f=0.95)
    env2.reset(seed=0)
    reward, discount = env2.product.rewards(0.9, 0.95)
    for a in (0, 0, 1, 0):
        _, r, _, _, info = env2.step(a)
        c = info["choice"]
        assert r == reward[c] and info["discount"] == discount[c]
        assert r == pytest.approx(0.1 if info["accepting"] else 0.0)


def _mask(env: EPMDPEnv) -> np.ndarray:
    return env.action_masks().astype(np.int8)


def test_random_rollouts_on_case1_end_properly(case1_model):
    env = EPMDPEnv(case1_model)
    sink = env.product.sink
    outcomes = []
    for ep in range(30):
        env.reset(seed=100 + ep)
        env.action_space.seed(100 + ep)
        t = 0
        while True:
            obs, r, term, trunc, info = env.step(env.action_space.sample(mask=_mask(env)))
            t += 1
            assert not (term and trunc)
            if term:
                assert obs == sink and r == 0.0 and not info["accepting"]
                # Absorbing: the sink's self-loop, nothing to earn.
                obs, r, term, _, info = env.step(0)
                assert obs == sink and r == 0.0 and term
                assert info["action_names"] == ["sink"]
                break
            if trunc:
                assert t == env.max_steps and obs != sink
                break
            assert t < env.max_steps
        outcomes.append("term" if term else "trunc")
    assert "term" in outcomes  # a random walk soon breaks G !u or its F G t guess
    # A short horizon truncates the episodes that have not terminated by then.
    short = EPMDPEnv(env.product, max_steps=3)
    for ep in range(10):
        short.reset(seed=ep)
        for t in range(1, 4):
            _, _, term, trunc, _ = short.step(4)  # R: remain
            if term:
                break
            assert trunc == (t == 3)
    assert short.elapsed_steps == 3


def test_tabular_q_learning_finds_the_optimal_policy_on_example1(example1):
    env = example1
    p = env.product
    n_s, n_a = env.observation_space.n, env.action_space.n
    q = np.zeros((n_s, n_a))
    rng = np.random.default_rng(7)
    eps, alpha = 0.2, 0.5
    steps = 0
    episode = 0
    while steps < 4000:
        obs, info = env.reset(seed=episode)
        episode += 1
        done = False
        while not done:
            valid = np.flatnonzero(info["action_mask"])
            if rng.random() < eps:
                a = int(rng.choice(valid))
            else:
                a = int(valid[np.argmax(q[obs, valid])])
            obs2, r, term, trunc, info = env.step(a)
            nxt = 0.0 if term else q[obs2, np.flatnonzero(info["action_mask"])].max()
            q[obs, a] += alpha * (r + info["discount"] * nxt - q[obs, a])
            obs = obs2
            steps += 1
            done = term or trunc
    # Greedy policy: global choice index = choice_ptr[x] + argmax over valid actions.
    width = np.diff(p.choice_ptr)
    local = np.array([np.argmax(q[x, : width[x]]) for x in range(n_s)])
    policy = policy_from_local(p, local)
    np.testing.assert_array_equal(policy, p.choice_ptr[:-1] + local)
    np.testing.assert_array_equal(env.policy_from_q(q), policy)
    assert policy_probability_product(p, policy) == pytest.approx(1.0, abs=1e-9)
    assert max_probability_product(p).pmax == pytest.approx(1.0, abs=1e-9)
    # The learned values are the discounted reward of an accepting cycle, not 0.
    x0 = int(p.init_states[0])
    assert q[x0].max() > 0.5
