"""Toy-text environments with the PL-MDP's conventions step like the converted PL-MDP."""

from __future__ import annotations

import numpy as np
import pytest

from ltlrl.envs import toytext_env
from ltlrl.models import load_model


@pytest.mark.parametrize("env_id", ["FrozenLake-v1", "CliffWalkingSlippery-v1"])
def test_env_steps_follow_the_converted_model(env_id):
    """Empirical successor frequencies of every (cell, action) visited by a random walk
    match the PL-MDP's probabilities, and every successor is in the model's support."""
    env = toytext_env(env_id)
    model = load_model(f"gym:{env_id}")
    rng = np.random.default_rng(0)
    counts: dict[tuple[int, int], dict[int, int]] = {}
    obs, _ = env.reset(seed=1)
    assert obs == model.initial
    for _ in range(60_000):
        a = int(rng.integers(4))
        nxt, _, terminated, truncated, _ = env.step(a)
        assert not terminated
        row = counts.setdefault((int(obs), a), {})
        row[int(nxt)] = row.get(int(nxt), 0) + 1
        obs = nxt
        if truncated:
            obs, _ = env.reset()
    for (s, a), row in counts.items():
        succ, prob = model.successors(int(model.choice_ptr[s]) + a)
        expected = dict(zip(succ.tolist(), prob.tolist(), strict=True))
        n = sum(row.values())
        assert set(row) <= set(expected)
        if n >= 300:
            for t, p in expected.items():
                assert abs(row.get(t, 0) / n - p) < 5 * np.sqrt(p * (1 - p) / n) + 1e-9


def test_terminal_cells_absorb_and_falls_enter_the_cliff():
    env = toytext_env("gym:CliffWalking-v1")
    obs, _ = env.reset(seed=0)
    assert obs == 36
    obs, reward, terminated, truncated, _ = env.step(1)  # RIGHT: off the cliff
    assert (obs, reward, terminated, truncated) == (37, -100, False, False)
    for a in range(4):
        obs, reward, terminated, _, info = env.step(a)
        assert (obs, reward, terminated, info) == (37, 0.0, False, {"absorbed": True})
    obs, _ = env.reset()
    assert obs == 36
    assert env.step(0)[0] == 24  # a fresh episode moves again
