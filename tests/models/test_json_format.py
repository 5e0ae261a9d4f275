"""The ``ltlrl-plmdp/1`` JSON format: semantics, canonical order, errors, agreement with TOML."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from ltlrl.models import ModelError, load_grid_toml, load_plmdp_json, plmdp_to_dict
from tests.models.helpers import label_dist, successors

E = frozenset()
BASE = {
    "format": "ltlrl-plmdp/1",
    "states": ["s0", "s1"],
    "actions": ["a", "b"],
    "initial": "s0",
    "transitions": [["s0", "a", "s1", 0.5], ["s0", "a", "s0", 0.5], ["s1", "b", "s0", 1.0]],
    "labels": {"s1": [[["p"], 0.25], [[], 0.75]]},
}


def fs(*props: str) -> frozenset[str]:
    return frozenset(props)


def variant(**changes) -> str:
    doc = copy.deepcopy(BASE)
    for k, v in changes.items():
        if v is DELETE:
            del doc[k]
        else:
            doc[k] = v
    return json.dumps(doc)


DELETE = object()


def test_base_model():
    m = load_plmdp_json(variant())
    m.validate()
    assert m.state_names == ("s0", "s1") and m.action_names == ("a", "b")
    assert m.initial == 0 and m.initial_label is None
    assert m.props == ("p",)
    assert successors(m, "s0", "a") == {"s0": 0.5, "s1": 0.5}
    assert m.trans_next.tolist() == [0, 1, 0]  # successors sorted by state index
    assert label_dist(m, "s0") == {E: 1.0}  # no entry: the empty set with probability 1
    assert label_dist(m, "s1") == {E: 0.75, fs("p"): 0.25}
    assert m.task is None and m.horizon is None and m.name == ""
    assert m.grid is None


def test_rows_are_summed_and_choices_follow_the_actions_list():
    m = load_plmdp_json(
        variant(
            actions=["z", "a", "m"],
            transitions=[
                ["s0", "m", "s1", 0.25],
                ["s0", "a", "s1", 1.0],
                ["s0", "m", "s0", 0.5],
                ["s0", "m", "s1", 0.25],
                ["s1", "m", "s1", 1.0],
                ["s1", "z", "s0", 0.0],
                ["s1", "z", "s1", 1.0],
                ["s0", "z", "s0", 1.0],
            ],
        )
    )
    assert m.enabled_actions(0) == ["z", "a", "m"]
    assert m.enabled_actions(1) == ["z", "m"]
    assert successors(m, "s0", "m") == {"s0": 0.5, "s1": 0.5}
    assert successors(m, "s1", "z") == {"s1": 1.0}  # probability-0 rows are dropped
    assert m.choice_ptr.tolist() == [0, 3, 5]
    assert m.choice_action.tolist() == [0, 1, 2, 0, 2]


def test_labels_props_and_initial_label():
    m = load_plmdp_json(
        variant(
            labels={"s0": [[["q", "p"], 0.5], [["q"], 0.25], [["q"], 0.25]], "s1": [[["r"], 1]]},
            props=["r", "q", "p", "unused"],
            initial_label=["p"],
            task="G F p",
            horizon=7,
            name="m",
            description="text",
            assumptions=["one", "two"],
        )
    )
    assert m.props == ("r", "q", "p", "unused")  # declared order is kept
    assert label_dist(m, "s0") == {fs("p", "q"): 0.5, fs("q"): 0.5}
    assert m.labels(0)[0].tolist() == [0b010, 0b110]  # sorted by bitmask
    assert m.initial_label == 0b100
    assert (m.task, m.horizon, m.name) == ("G F p", 7, "m")


def test_default_props_are_sorted_union():
    m = load_plmdp_json(
        variant(labels={"s0": [[["z", "b"], 1]], "s1": [[["a"], 1]]}, initial_label=["k"])
    )
    assert m.props == ("a", "b", "k", "z")


def test_file_and_name(tmp_path):
    p = tmp_path / "tiny.json"
    p.write_text(variant())
    assert load_plmdp_json(p).name == "tiny"
    assert load_plmdp_json(str(p)).name == "tiny"
    p.write_text(variant(states=["s0", "s0"]))
    with pytest.raises(ModelError, match=rf"^{p}: states\[1\]: duplicate state name 's0'$"):
        load_plmdp_json(p)


def test_missing_file():
    with pytest.raises(ModelError, match=r"^no such model file: nowhere\.json$"):
        load_plmdp_json("nowhere.json")


def test_round_trip():
    m = load_plmdp_json(variant(props=["p", "q"], initial_label=[], task="F p", horizon=3))
    again = load_plmdp_json(json.dumps(plmdp_to_dict(m)))
    for key in (
        "choice_ptr",
        "choice_action",
        "trans_ptr",
        "trans_next",
        "trans_prob",
        "label_ptr",
        "label_set",
        "label_prob",
    ):
        assert np.array_equal(getattr(m, key), getattr(again, key)), key
    assert (again.props, again.initial_label, again.task, again.horizon) == (
        ("p", "q"),
        0,
        "F p",
        3,
    )


BAD_JSON = [
    ('{"format": ', r"^<string>: invalid JSON at line 1, column 12: Expecting value$"),
    (
        '{\n  "format": "ltlrl-plmdp/1",\n  "states": [,]\n}',
        r"^<string>: invalid JSON at line 3, column 14: Expecting value$",
    ),
    ("[1, 2]", r"^<string>: expected a JSON object at the top level$"),
    (
        variant(format="ltlrl-plmdp/2"),
        r"^<string>: format: expected 'ltlrl-plmdp/1', got \"ltlrl-plmdp/2\"$",
    ),
    (variant(format=DELETE), r"^<string>: missing key 'format'$"),
    (variant(states=DELETE), r"^<string>: missing key 'states'$"),
    (variant(actions=DELETE), r"^<string>: missing key 'actions'$"),
    (variant(initial=DELETE), r"^<string>: missing key 'initial'$"),
    (variant(transitions=DELETE), r"^<string>: missing key 'transitions'$"),
    (variant(labels=DELETE), r"^<string>: missing key 'labels'$"),
    (variant(intial="s0"), r"^<string>: unknown key 'intial' \(known keys: format, states, "),
    (variant(states=[]), r"^<string>: states: expected a non-empty list of state names$"),
    (variant(states="s0"), r"^<string>: states: expected a non-empty list of state names$"),
    (variant(states=["s0", 1]), r"^<string>: states\[1\]: expected a non-empty string, got 1$"),
    (variant(states=["s0", ""]), r"^<string>: states\[1\]: expected a non-empty string"),
    (variant(states=["s0", "s1", "s0"]), r"^<string>: states\[2\]: duplicate state name 's0'$"),
    (variant(actions=["a", "b", "a"]), r"^<string>: actions\[2\]: duplicate action name 'a'$"),
    (variant(initial="s9"), r"^<string>: initial: unknown state \"s9\"$"),
    (variant(initial=0), r"^<string>: initial: unknown state 0$"),
    (variant(transitions={}), r"^<string>: transitions: expected a list of "),
    (
        variant(transitions=[["s0", "a", "s1", 1.0], ["s9", "b", "s0", 1.0]]),
        r"^<string>: transitions\[1\]: unknown state \"s9\"$",
    ),
    (
        variant(transitions=[["s0", "a", "s1", 1.0], ["s1", "b", "s9", 1.0]]),
        r"^<string>: transitions\[1\]: unknown state \"s9\"$",
    ),
    (
        variant(transitions=[["s0", "a", "s1", 1.0], ["s1", "c", "s0", 1.0]]),
        r"^<string>: transitions\[1\]: unknown action \"c\"$",
    ),
    (
        variant(transitions=[["s0", "a", "s1"]]),
        r"^<string>: transitions\[0\]: expected \[state, action, next_state, prob\], got ",
    ),
    (
        variant(transitions=[["s0", "a", "s1", 1.5], ["s1", "b", "s0", 1.0]]),
        r"^<string>: transitions\[0\]: probability 1.5 outside \[0, 1\]$",
    ),
    (
        variant(transitions=[["s0", "a", "s1", -0.5], ["s1", "b", "s0", 1.0]]),
        r"^<string>: transitions\[0\]: probability -0.5 outside \[0, 1\]$",
    ),
    (
        variant(transitions=[["s0", "a", "s1", "1"], ["s1", "b", "s0", 1.0]]),
        r"^<string>: transitions\[0\]: probability must be a number, got \"1\"$",
    ),
    (
        variant(transitions=[["s0", "a", "s1", True], ["s1", "b", "s0", 1.0]]),
        r"^<string>: transitions\[0\]: probability must be a number, got true$",
    ),
    (
        '{"format": "ltlrl-plmdp/1", "states": ["s"], "actions": ["a"], "initial": "s", '
        '"transitions": [["s", "a", "s", NaN]], "labels": {}}',
        r"^<string>: transitions\[0\]: probability must be a number, got NaN$",
    ),
    (
        variant(
            transitions=[["s0", "a", "s1", 0.5], ["s0", "a", "s0", 0.4], ["s1", "b", "s0", 1.0]]
        ),
        r"^<string>: state 's0', action 'a': transition probabilities sum to 0.9, not 1$",
    ),
    (
        variant(
            transitions=[["s0", "a", "s1", 0.7], ["s0", "a", "s1", 0.7], ["s1", "b", "s0", 1.0]]
        ),
        r"^<string>: state 's0', action 'a': transition probabilities sum to 1.4, not 1$",
    ),
    (
        variant(transitions=[["s0", "a", "s1", 1.0]]),
        r"^<string>: state 's1' has no enabled action \(no transition leaves it\)$",
    ),
    (variant(labels=[]), r"^<string>: labels: expected an object mapping state names"),
    (variant(labels={"s9": [[[], 1]]}), r"^<string>: labels: unknown state 's9'$"),
    (variant(labels={"s1": []}), r"^<string>: labels\['s1'\]: empty label distribution$"),
    (variant(labels={"s1": {"p": 1}}), r"^<string>: labels\['s1'\]: expected a list of "),
    (
        variant(labels={"s1": [[["p"], 0.5], [[], 0.3]]}),
        r"^<string>: labels\['s1'\]: label probabilities sum to 0.8, not 1$",
    ),
    (
        variant(labels={"s1": [[["p"], 1.5]]}),
        r"^<string>: labels\['s1'\]\[0\]: probability 1.5 outside \[0, 1\]$",
    ),
    (
        variant(labels={"s1": [["p", 1]]}),
        r"^<string>: labels\['s1'\]\[0\]: expected a list of proposition names, got \"p\"$",
    ),
    (
        variant(labels={"s1": [[["p"], 0.5, 3]]}),
        r"^<string>: labels\['s1'\]\[0\]: expected \[\[prop, \.\.\.\], prob\], got ",
    ),
    (
        variant(labels={"s1": [[["p", 3], 1]]}),
        r"^<string>: labels\['s1'\]\[0\]: proposition names must be non-empty strings, got 3$",
    ),
    (variant(props=["q"]), r"^<string>: proposition 'p' is used but not declared in props$"),
    (variant(props=["p", "p"]), r"^<string>: props: duplicate proposition 'p'$"),
    (variant(props="p"), r"^<string>: props: expected a list of proposition names"),
    (variant(initial_label="p"), r"^<string>: initial_label: expected a list of proposition"),
    (variant(horizon=0), r"^<string>: horizon: expected a positive integer, got 0$"),
    (variant(horizon=1.5), r"^<string>: horizon: expected a positive integer, got 1.5$"),
    (variant(horizon=True), r"^<string>: horizon: expected a positive integer, got true$"),
    (variant(task=3), r"^<string>: task: expected an LTL formula as a string$"),
    (variant(name=3), r"^<string>: name: expected a string$"),
    (
        variant(description={"a": 1}),
        r"^<string>: description: expected a string or a list of strings$",
    ),
    (
        variant(labels={"s1": [[[f"p{i}"], 1 / 64] for i in range(64)]}),
        r"^<string>: props: 64 propositions, at most 63 supported$",
    ),
]


@pytest.mark.parametrize("text, message", BAD_JSON)
def test_malformed_json(text, message):
    with pytest.raises(ModelError, match=message):
        load_plmdp_json(text)


# --- the same tiny model in both formats --------------------------------------------------

TINY_TOML = """
rows = 1
cols = 3
start = [0, 0]
slip = 0.2
map = ". p q"
[legend]
p = { a = 0.5, b = 1 }
q = [[["a"], 0.25], [[], 0.75]]
"""

TINY_JSON = {
    "format": "ltlrl-plmdp/1",
    "states": ["r0c0", "r0c1", "r0c2"],
    "actions": ["N", "S", "E", "W", "R"],
    "initial": "r0c0",
    "transitions": [
        # written out by hand, several rows per target where two outcomes coincide
        ["r0c0", "N", "r0c0", 0.8],
        ["r0c0", "N", "r0c0", 0.1],
        ["r0c0", "N", "r0c1", 0.1],
        ["r0c0", "S", "r0c0", 0.8],
        ["r0c0", "S", "r0c0", 0.1],
        ["r0c0", "S", "r0c1", 0.1],
        ["r0c0", "E", "r0c1", 0.8],
        ["r0c0", "E", "r0c0", 0.1],
        ["r0c0", "E", "r0c0", 0.1],
        ["r0c0", "W", "r0c0", 0.8],
        ["r0c0", "W", "r0c0", 0.1],
        ["r0c0", "W", "r0c0", 0.1],
        ["r0c0", "R", "r0c0", 1.0],
        ["r0c1", "N", "r0c1", 0.8],
        ["r0c1", "N", "r0c0", 0.1],
        ["r0c1", "N", "r0c2", 0.1],
        ["r0c1", "S", "r0c1", 0.8],
        ["r0c1", "S", "r0c0", 0.1],
        ["r0c1", "S", "r0c2", 0.1],
        ["r0c1", "E", "r0c2", 0.8],
        ["r0c1", "E", "r0c1", 0.1],
        ["r0c1", "E", "r0c1", 0.1],
        ["r0c1", "W", "r0c0", 0.8],
        ["r0c1", "W", "r0c1", 0.1],
        ["r0c1", "W", "r0c1", 0.1],
        ["r0c1", "R", "r0c1", 1.0],
        ["r0c2", "N", "r0c2", 0.8],
        ["r0c2", "N", "r0c1", 0.1],
        ["r0c2", "N", "r0c2", 0.1],
        ["r0c2", "S", "r0c2", 0.8],
        ["r0c2", "S", "r0c1", 0.1],
        ["r0c2", "S", "r0c2", 0.1],
        ["r0c2", "E", "r0c2", 0.8],
        ["r0c2", "E", "r0c2", 0.1],
        ["r0c2", "E", "r0c2", 0.1],
        ["r0c2", "W", "r0c1", 0.8],
        ["r0c2", "W", "r0c2", 0.1],
        ["r0c2", "W", "r0c2", 0.1],
        ["r0c2", "R", "r0c2", 1.0],
    ],
    "labels": {"r0c1": [[["a", "b"], 0.5], [["b"], 0.5]], "r0c2": [[["a"], 0.25], [[], 0.75]]},
}


def test_json_and_toml_give_the_same_arrays():
    g = load_grid_toml(TINY_TOML)
    j = load_plmdp_json(json.dumps(TINY_JSON))
    assert g.state_names == j.state_names
    assert g.action_names == j.action_names
    assert g.props == j.props == ("a", "b")
    assert g.initial == j.initial == 0
    for key in ("choice_ptr", "choice_action", "trans_ptr", "trans_next", "label_ptr", "label_set"):
        assert getattr(g, key).dtype == getattr(j, key).dtype, key
        assert np.array_equal(getattr(g, key), getattr(j, key)), key
    assert np.allclose(g.trans_prob, j.trans_prob, rtol=0, atol=1e-15)
    assert np.allclose(g.label_prob, j.label_prob, rtol=0, atol=1e-15)
    assert g.trans_ptr.tolist() == [0, 2, 4, 6, 7, 8, 11, 14, 16, 18, 19, 21, 23, 24, 26, 27]
    assert g.label_set.tolist() == [0, 2, 3, 0, 1]
