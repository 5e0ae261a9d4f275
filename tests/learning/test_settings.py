"""Settings objects: defaults written once, recipes as instances, the CLI derived from them."""

import argparse
import dataclasses

import pytest

from ltlrl.learning import RECIPES, QLearning, resolve
from ltlrl.learning.settings import add_arguments, learning_fields, overrides_from


def test_robust_recipe_is_the_class_defaults_and_bounded_the_default():
    from ltlrl.learning import DEFAULT_RECIPE, Bounded, ModelBased

    assert RECIPES["robust"] == QLearning() and DEFAULT_RECIPE == "bounded"
    assert isinstance(resolve(), Bounded) and resolve(None, episodes=7).episodes == 7
    assert isinstance(RECIPES["model-based"], ModelBased)  # the former default stays


def test_paper_recipe_is_algorithm_2_as_published():
    p = RECIPES["paper"]
    assert (p.r_f, p.gamma_f, p.epsilon, p.alpha, p.q_init) == (
        0.99,
        0.9999,
        "inverse",
        "inverse",
        0.0,
    )
    assert p.counterfactual is False and p.target is None and p.episodes == 2000


def test_peer_recipes_follow_their_papers():
    z = RECIPES["zeta-reach"]
    assert (z.reward, z.zeta, z.epsilon, z.alpha, z.reset_on_accept) == (
        "zeta-reach",
        0.99,
        0.1,
        0.1,
        True,
    )
    k = RECIPES["kc"]
    assert (k.reward, k.kc_u, k.kc_k, k.gamma_f, k.q_init, k.steps) == (
        "k-counter",
        0.1,
        10,
        0.99,
        pytest.approx(2 * 0.1),
        300,
    )
    assert k.counterfactual and k.reset_on_accept


@pytest.mark.parametrize(
    "bad,match",
    [
        (dict(target=2.0), "target"),
        (dict(target=-0.5), "target"),
        (dict(r_f=1.0), "r_F"),
        (dict(steps=0), "must be int ≥ 1 or none"),
        (dict(epsilon="nonsense"), "nonsense"),
        (dict(zeta=1.0), "ζ"),
        (dict(episodes=-1), "episodes"),
        (dict(reward="other"), "reward"),
    ],
)
def test_bad_settings_are_refused(bad, match):
    with pytest.raises(ValueError, match=match):
        resolve("robust", **bad)


def test_unknown_setting_and_recipe():
    with pytest.raises(TypeError, match="unknown learning setting"):
        resolve("robust", r_F=0.9)
    with pytest.raises(ValueError, match="no recipe"):
        resolve("nope")


def test_every_field_has_a_flag_with_its_help():
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    flags = {a.dest: a for a in parser._actions}
    for f in dataclasses.fields(QLearning):
        assert f.name in flags, f.name
        assert f.metadata["help"] in flags[f.name].help.replace("%%", "%")
    args = parser.parse_args(
        [
            "--r-f",
            "0.9",
            "--no-counterfactual",
            "--epsilon",
            "inverse",
            "--alpha",
            "0.2",
            "--target",
            "0",
            "--reward",
            "zeta-reach",
        ]
    )
    over = overrides_from(args)
    assert over == {
        "r_f": 0.9,
        "counterfactual": False,
        "epsilon": "inverse",
        "alpha": 0.2,
        "target": None,
        "reward": "zeta-reach",
    }
    assert resolve("paper", **over).r_f == 0.9


def test_learning_fields_describe_schedules():
    f = learning_fields(RECIPES["robust"])
    assert f["epsilon"] == "constant:0.1" and f["alpha"].startswith("exponential:")
    assert "episodes" not in f and "target" not in f and "r_f" in f
