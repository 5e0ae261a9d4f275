"""``ltlrl.learn``, the one composition root: the default recipe on a model, the same run
as the command line's, an environment as a source, τ by one rule for every source, the
recipe chosen by one rule, and no other way in."""

from __future__ import annotations

import ast
import json
from pathlib import Path

import gymnasium
import numpy as np
import pytest

import ltlrl
import ltlrl.learning
from ltlrl.cli import main
from ltlrl.envs import EnvSimulator, EnvSource, toytext_env
from ltlrl.errors import TaskError
from ltlrl.learning import RECIPES, ModelSource, Source, episode_length, resolve
from ltlrl.learning.recipe_choice import choose_recipe
from ltlrl.models.toytext import load_toytext

SRC = Path(ltlrl.__file__).resolve().parent


@pytest.fixture(scope="module")
def case1():
    return ltlrl.load_model("case1")


@pytest.fixture(scope="module")
def default_run(case1):
    """``ltlrl.learn`` on case 1 with nothing but a seed: the default recipe."""
    return ltlrl.learn(case1, seed=1)


def test_the_default_recipe_learns_a_model_and_certifies_it(default_run):
    r = default_run
    assert r.learner == "bounded" and r.settings == RECIPES["bounded"]
    assert r.stop_reason == "converged" and r.certificate["stop"] == "certified gap"
    assert r.pmax == pytest.approx(1.0, abs=1e-9)
    # Its contract: the policy's certified lower bound within ε of the bound on Pmax.
    lower, eps = r.certificate["lower_bound"], r.settings.epsilon_gap
    assert 1.0 - eps <= lower <= r.policy_probability + 1e-12
    assert r.certificate["upper_bound"] >= r.pmax - 1e-12
    assert r.state.settings["simulator"] == "table" and r.state.settings["tau"] == 100


def test_the_command_line_runs_the_same_root(default_run, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["learn", "case1", "--seed", "1", "--out", str(out), "--json", "--quiet"]) == 0
    summary = json.loads(capsys.readouterr().out)
    saved = np.load(out / "q.npz")
    assert np.array_equal(saved["policy"], default_run.policy)
    assert np.array_equal(saved["q"], default_run.q)
    assert summary["policy_probability"] == default_run.policy_probability
    assert summary["lower_bound"] == default_run.certificate["lower_bound"]
    record = {k: v for k, v in summary["fingerprint"].items() if k != "settings"}
    assert record == {k: v for k, v in default_run.state.settings.items() if k != "labels"}


def test_ltlrl_learning_has_no_learn_of_its_own():
    with pytest.raises(AttributeError, match="the way in is ltlrl.learn"):
        ltlrl.learning.learn  # noqa: B018


def test_an_environment_is_a_source():
    task = "F goal & G !hole"
    kw = dict(recipe="paper", episodes=60, seed=4)
    via_source = ltlrl.learn(EnvSource(toytext_env("FrozenLake-v1")), task, **kw)
    via_env = ltlrl.learn(toytext_env("FrozenLake-v1"), task, **kw)  # its built-in labeller
    assert isinstance(via_source.simulator, EnvSimulator)
    assert np.array_equal(via_env.q, via_source.q) and via_env.steps == via_source.steps
    rec = via_source.state.settings
    assert (rec["simulator"], rec["model"], rec["tau"]) == ("env", "FrozenLake-v1", 100)
    assert rec["env"]["id"] == "FrozenLake-v1" and "model_hash" not in rec
    assert via_source.pmax is None  # no exact model given: nothing scored it


def test_an_environment_source_with_its_model_is_scored_exactly():
    model = load_toytext("FrozenLake-v1")
    source = EnvSource(toytext_env("FrozenLake-v1"), model=model)
    r = ltlrl.learn(source, model.task, "paper", episodes=60, seed=4, check_every=30)
    free = ltlrl.learn(
        source, model.task, "paper", episodes=60, seed=4, check_every=30, verify=False
    )
    exact = ltlrl.max_probability(model, model.task).pmax
    assert r.pmax == pytest.approx(exact, abs=1e-6) and free.pmax is None
    assert np.array_equal(r.q, free.q)  # scoring reads nothing the learner sees


def test_both_sources_are_sources():
    model = ltlrl.load_model("example1")
    assert isinstance(ModelSource(model), Source)
    assert isinstance(EnvSource(toytext_env("FrozenLake-v1")), Source)


class Ring(gymnasium.Env):
    """Three cells, no time limit; ``b`` holds in cell 2."""

    observation_space = gymnasium.spaces.Discrete(3)
    action_space = gymnasium.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.s = 0
        return self.s, {}

    def step(self, a):
        self.s = (self.s + 1 + int(a)) % 3
        return self.s, 0.0, False, False, {}


def ring_source() -> EnvSource:
    return EnvSource(Ring(), lambda obs, info: {"b"} if obs == 2 else set(), ["b"])


def test_tau_is_one_rule_for_every_source(case1):
    """τ = the settings' steps, else the source's own episode length; neither is the same
    error for a model and an environment; the longest episode must fit a time limit."""
    paper, zeta = resolve("paper"), resolve("zeta-reach")
    fl = EnvSource(toytext_env("FrozenLake-v1"))
    assert episode_length(paper, ModelSource(case1)) == case1.horizon == 100
    assert episode_length(paper, fl) == 100  # the environment's time limit
    assert episode_length(paper.replace(steps=7), ModelSource(case1)) == 7
    assert episode_length(paper.replace(steps=7), fl) == 7
    # zeta-reach counts τ = 30 from the last acceptance, episodes up to 300 steps in all
    assert zeta.longest_episode(30) == 300 and paper.longest_episode(30) == 30
    with pytest.raises(ltlrl.envs.EnvError, match="truncates episodes after 100 steps"):
        episode_length(zeta.replace(steps=50), fl)
    no_horizon = ModelSource(case1, name="case1-without-horizon")
    no_horizon.horizon = None
    for source in (no_horizon, ring_source()):
        with pytest.raises(TaskError, match="records no episode length .* would never end"):
            episode_length(paper, source)
        with pytest.raises(TaskError, match="would never end"):
            ltlrl.learn(source, "F b" if source.kind == "env" else None, "paper", episodes=1)
    r = ltlrl.learn(ring_source(), "F b", "paper", episodes=20, steps=5)
    assert r.state.settings["tau"] == 5 and r.steps <= 20 * 5


def test_tau_is_computed_in_one_place():
    """Only :func:`episode_length` turns a learner's ``steps`` into τ: no other module of
    the package reads a settings object's ``steps`` (``ProductEnv``, an environment for
    other RL libraries, reads it as the default of its own ``max_steps``)."""
    readers = set()
    for path in SRC.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Attribute) and node.attr == "steps":
                owner = node.value.attr if isinstance(node.value, ast.Attribute) else None
                name = node.value.id if isinstance(node.value, ast.Name) else owner
                if name in ("cfg", "settings", "recipe", "config"):
                    readers.add(path.relative_to(SRC).as_posix())
    assert readers == {"learning/source.py", "envs/product_env.py"}


def test_the_recipe_is_chosen_by_one_rule():
    learners = {"q-learning": type(RECIPES["robust"]), "model-based": type(RECIPES["model-based"])}
    assert choose_recipe(None) == "bounded"
    assert choose_recipe("paper") == "paper"
    assert choose_recipe(None, kept="kc") == "kc"  # a resumed run keeps its own
    assert choose_recipe(None, learner="q-learning", learners=learners, kept="kc") == "robust"
    with pytest.raises(ltlrl.errors.SettingsError, match="not a recipe of the model-based"):
        choose_recipe("paper", learner="model-based", learners=learners)


def test_the_frontier_is_a_setting_of_every_learner():
    """Without the frontier no memoryless policy satisfies example 1's task (the paper's
    point), for the bounded and the model-based learner as for Q-learning."""
    model = ltlrl.load_model("example1")
    for recipe in ("bounded", "model-based", "paper"):
        r = ltlrl.learn(model, None, recipe, seed=0, frontier=False, episodes=300)
        assert not r.spec.frontier and r.state.settings["frontier"] is False
        assert r.pmax == pytest.approx(1.0, abs=1e-9)  # Pmax itself needs no frontier
        assert r.policy_probability == pytest.approx(0.0, abs=1e-12)


def test_a_text_is_not_a_source():
    with pytest.raises(TypeError, match="cannot learn from a str"):
        ltlrl.learn("case1", None)
