"""Gymnasium's toy-text maps as PL-MDPs (ltlrl.models.toytext), checked against the
environments' own transition tables and against Storm."""

from __future__ import annotations

import json

import gymnasium
import numpy as np
import pytest

from ltlrl.analysis import max_probability
from ltlrl.cli import main
from ltlrl.models import ModelError, load_model
from ltlrl.models.toytext import fall_cell, toytext_labeler

IDS = ("FrozenLake-v1", "FrozenLake8x8-v1", "CliffWalking-v1", "CliffWalkingSlippery-v1")


def _table_pmax(env_id: str, iters: int = 100_000) -> float:
    """Pmax of reaching the goal without a hole or a fall, by value iteration straight
    on the environment's table P (a loss is a hole entered or a -100 step)."""
    env = gymnasium.make(env_id)
    u = env.unwrapped
    n = u.observation_space.n
    goal = n - 1
    v = np.zeros(n)
    v[goal] = 1.0
    bad = np.zeros(n, bool)
    if hasattr(u, "desc"):
        bad = np.array([bytes(c) == b"H" for c in u.desc.ravel()])
    for _ in range(iters):
        new = v.copy()
        for s in range(n):
            if s == goal or bad[s]:
                continue
            new[s] = max(
                sum(p * (0.0 if r == -100 else v[t]) for p, t, r, _ in u.P[s][a]) for a in u.P[s]
            )
        if np.abs(new - v).max() < 1e-13:
            break
        v = new
    return float(v[int(np.argmax(u.initial_state_distrib))])


@pytest.mark.parametrize("env_id", IDS)
def test_pmax_matches_the_environments_own_table(env_id):
    model = load_model(f"gym:{env_id}")
    assert max_probability(model, model.task).pmax == pytest.approx(_table_pmax(env_id), abs=1e-7)


@pytest.mark.parametrize("env_id", ["FrozenLake-v1", "CliffWalkingSlippery-v1"])
def test_pmax_matches_storm(env_id):
    pytest.importorskip("stormpy")
    from tests.storm_oracle import storm_pmax

    model = load_model(f"gym:{env_id}")
    for task in (model.task, "G F goal", "F (goal | hole | cliff)"):
        task = task.replace(" | hole", "") if "Cliff" in env_id else task.replace(" | cliff", "")
        assert max_probability(model, task).pmax == pytest.approx(storm_pmax(model, task), abs=1e-6)


def test_frozen_lake_structure():
    model = load_model("gym:FrozenLake-v1")
    env = gymnasium.make("FrozenLake-v1").unwrapped
    assert model.num_states == 16 and model.initial == 0
    assert model.action_names == ("LEFT", "DOWN", "RIGHT", "UP")
    assert model.state_names[5] == "5" and model.horizon == 100
    assert model.props == ("start", "frozen", "hole", "goal")
    letters = {"S": "start", "F": "frozen", "H": "hole", "G": "goal"}
    for s in range(16):
        (mask,), (p,) = model.labels(s)
        assert p == 1.0
        assert model.label_names(int(mask)) == {letters[env.desc.ravel()[s].decode()]}
    # 6 -> DOWN slips to 5 (hole), 10 (frozen) and 7 (hole), 1/3 each.
    nxt, prob = model.successors(int(model.choice_ptr[6]) + 1)
    assert list(nxt) == [5, 7, 10] and np.allclose(prob, 1 / 3)
    for s in (5, 7, 11, 12, 15):  # holes and the goal: absorbing
        for c in model.choices(s):
            assert list(model.successors(c)[0]) == [s]


def test_cliff_falls_enter_the_cliff():
    model = load_model("gym:CliffWalking-v1")
    env = gymnasium.make("CliffWalking-v1")
    assert model.initial == 36 and model.horizon == 4 * 48
    assert fall_cell(env, 36) == 37 and fall_cell(env, 30) == 42
    # 36 -> RIGHT falls into 37, which is absorbing and labelled cliff.
    assert list(model.successors(int(model.choice_ptr[36]) + 1)[0]) == [37]
    assert model.label_names(int(model.labels(37)[0][0])) == {"cliff"}
    assert model.label_names(int(model.labels(47)[0][0])) == {"goal"}
    assert all(list(model.successors(c)[0]) == [47] for c in model.choices(47))
    lab = toytext_labeler(env)
    assert lab(40, {}) == {"cliff"} and lab(3, {}) == frozenset()
    assert lab.propositions == ("cliff", "goal")


def test_unknown_and_unsupported_ids():
    with pytest.raises(ModelError, match="doesn't exist"):
        load_model("gym:NoSuchEnv-v0")
    with pytest.raises(ModelError, match="no built-in labeller for TaxiEnv"):
        load_model("gym:Taxi-v4")


def _cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_check_by_id(capsys):
    code, out, err = _cli(
        capsys, "check", "gym:FrozenLake8x8-v1", "--ltl", "F goal & G !hole", "--json"
    )
    assert code == 0, err
    assert json.loads(out)["pmax"] == pytest.approx(_table_pmax("FrozenLake8x8-v1"), abs=1e-7)
    code, out, err = _cli(capsys, "check", "gym:Taxi-v4", "--ltl", "F goal")
    assert code == 2 and "no built-in labeller" in err and "Traceback" not in err
