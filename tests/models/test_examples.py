"""The bundled examples: they load, validate and say exactly what PAPER.md says."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ltlrl.logic import parse
from ltlrl.models import load_grid_toml, load_model
from tests.models.helpers import label_dist, reference_motion, same_dist, successors

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
FILES = ["example1.json", "case1.toml", "case2.toml", "case3.toml", "office.json"]
E = frozenset()


def fs(*props: str) -> frozenset[str]:
    return frozenset(props)


@pytest.mark.parametrize("name", FILES)
def test_example_loads_and_validates(name):
    m = load_model(EXAMPLES / name)
    m.validate()
    assert m.name == name.split(".")[0]
    assert m.task is not None and m.horizon is not None
    # the task parses, and every proposition it mentions is one the model labels
    atoms = {str(a) for a in parse(m.task).atoms()}
    assert atoms <= set(m.props)
    # the task in the file is the one in the matching .ltl file
    ltl = (EXAMPLES / (name.split(".")[0] + ".ltl")).read_text().splitlines()
    assert parse(m.task) == parse(next(x for x in ltl if x and not x.startswith("#")))


@pytest.mark.parametrize(
    "name, horizon, states, start",
    [
        ("example1.json", 100, 3, "s0"),
        ("case1.toml", 100, 20, "r0c0"),
        ("case2.toml", 100, 25, "r4c0"),
        ("case3.toml", 800, 25, "r4c0"),
        ("office.json", 150, 10, "S0"),
    ],
)
def test_example_sizes(name, horizon, states, start):
    m = load_model(EXAMPLES / name)
    assert m.horizon == horizon
    assert m.num_states == states
    assert m.state_names[m.initial] == start
    assert m.initial_label is None


def test_example1_is_fig1():
    m = load_model(EXAMPLES / "example1.json")
    assert m.state_names == ("s0", "s1", "s2")
    assert m.task == "G F r1 & G F r2"
    assert m.enabled_actions(0) == ["a01", "a02"]
    assert m.enabled_actions(1) == ["a10", "a11"]
    assert m.enabled_actions(2) == ["a20", "a22"]
    assert successors(m, "s0", "a01") == {"s1": 1.0}
    assert successors(m, "s0", "a02") == {"s2": 1.0}
    assert successors(m, "s1", "a10") == {"s0": 1.0}
    assert successors(m, "s1", "a11") == {"s1": 1.0}
    assert successors(m, "s2", "a20") == {"s0": 1.0}
    assert successors(m, "s2", "a22") == {"s2": 1.0}
    for i in range(3):
        assert label_dist(m, f"s{i}") == {fs(f"r{i}"): 1.0}


CASE1_T = {(1, 3), (3, 0), (3, 2)}
CASE1_U = {(0, 2), (2, 2), (4, 1), (4, 3)}


def test_case1_grid_and_labels():
    m = load_model(EXAMPLES / "case1.toml")
    assert m.task == "F G t & G !u"
    assert m.action_names == ("N", "S", "E", "W", "R")
    assert m.grid is not None and (m.grid.rows, m.grid.cols) == (5, 4)
    assert m.grid.obstacles == ()
    assert m.state_names == tuple(f"r{r}c{c}" for r in range(5) for c in range(4))
    assert m.props == ("t", "u")
    assert np.array_equal(m.choice_ptr, np.arange(0, 101, 5))
    for s in range(m.num_states):
        assert m.enabled_actions(s) == ["N", "S", "E", "W", "R"]
        r, c = int(m.grid.cell_row[s]), int(m.grid.cell_col[s])
        assert m.state_names[s] == f"r{r}c{c}"
        expected = fs("t") if (r, c) in CASE1_T else fs("u") if (r, c) in CASE1_U else E
        assert label_dist(m, m.state_names[s]) == {expected: 1.0}


def test_case1_motion_by_hand():
    m = load_model(EXAMPLES / "case1.toml")
    assert same_dist(successors(m, "r2c1", "N"), {"r1c1": 0.9, "r2c0": 0.05, "r2c2": 0.05})
    assert same_dist(successors(m, "r2c1", "E"), {"r2c2": 0.9, "r1c1": 0.05, "r3c1": 0.05})
    # corner (0, 0): N hits the wall (stays), slipping W hits the wall too
    assert same_dist(successors(m, "r0c0", "N"), {"r0c0": 0.95, "r0c1": 0.05})
    assert same_dist(successors(m, "r0c0", "E"), {"r0c0": 0.05, "r0c1": 0.9, "r1c0": 0.05})
    assert same_dist(successors(m, "r0c0", "S"), {"r0c0": 0.05, "r0c1": 0.05, "r1c0": 0.9})
    assert same_dist(successors(m, "r0c0", "W"), {"r0c0": 0.95, "r1c0": 0.05})
    assert successors(m, "r0c0", "R") == {"r0c0": 1.0}
    assert same_dist(successors(m, "r4c3", "S"), {"r4c3": 0.95, "r4c2": 0.05})
    assert same_dist(successors(m, "r4c3", "E"), {"r4c3": 0.95, "r3c3": 0.05})


@pytest.mark.parametrize("name", ["case1.toml", "case2.toml", "case3.toml"])
def test_case_motion_matches_reference(name):
    m = load_model(EXAMPLES / name)
    g = m.grid
    for s in range(m.num_states):
        r, c = int(g.cell_row[s]), int(g.cell_col[s])
        for a in "NSEWR":
            ref = reference_motion(g.rows, g.cols, set(), 0.1, r, c, a)
            assert same_dist(successors(m, m.state_names[s], a), ref), (r, c, a)


def test_case1_reach_avoid_values_match_paper():
    """F G t & G !u with certain labels and absorbing R: reach t avoiding u, maximised."""
    m = load_model(EXAMPLES / "case1.toml")
    S = m.num_states
    target = np.array([label_dist(m, n) == {fs("t"): 1.0} for n in m.state_names])
    bad = np.array([label_dist(m, n) == {fs("u"): 1.0} for n in m.state_names])
    v = target.astype(float)
    for _ in range(5000):
        q = np.add.reduceat(m.trans_prob * v[m.trans_next], m.trans_ptr[:-1])
        new = np.maximum.reduceat(q, m.choice_ptr[:-1])
        new[target], new[bad] = 1.0, 0.0
        if np.abs(new - v).max() < 1e-14:
            break
        v = new
    expected = [[1, 1, 0, 1], [1, 1, 0.9, 1], [1, 1, 0, 1], [1, 1, 1, 1], [1, 0, 0.9, 0]]
    assert np.allclose(v.reshape(5, 4), expected, atol=1e-6)
    assert S == 20


CASE2 = {
    (4, 4): {fs("Base1"): 1.0},
    (0, 4): {fs("Base2"): 1.0},
    (0, 0): {fs("Base3"): 1.0},
    (1, 3): {fs("Obs"): 0.9, E: 0.1},
    (2, 0): {fs("Obs"): 0.2, E: 0.8},
    (4, 3): {fs("Obs"): 0.1, E: 0.9},
}
CASE3 = {
    (4, 4): {fs("Base1"): 1.0},
    (0, 4): {fs("Base2"): 1.0},
    (0, 0): {fs("Base3"): 1.0},
    (1, 2): {fs("Obs"): 0.1, E: 0.9},
    (3, 0): {fs("Obs"): 0.9, E: 0.1},
    (4, 2): {fs("Obs"): 0.2, E: 0.8},
    (0, 2): {fs("Sply"): 0.5, E: 0.5},
    (2, 0): {fs("Sply"): 0.2, E: 0.8},
    (2, 4): {fs("Sply"): 0.8, E: 0.2},
}


@pytest.mark.parametrize("name, table", [("case2.toml", CASE2), ("case3.toml", CASE3)])
def test_case2_case3_labels_are_papers_table(name, table):
    m = load_model(EXAMPLES / name)
    assert (m.grid.rows, m.grid.cols) == (5, 5)
    for r in range(5):
        for c in range(5):
            assert same_dist(label_dist(m, f"r{r}c{c}"), table.get((r, c), {E: 1.0})), (r, c)


def test_case2_label_at_1_3():
    m = load_model(EXAMPLES / "case2.toml")
    s = m.state_names.index("r1c3")
    sets, probs = m.labels(s)
    obs = 1 << m.props.index("Obs")
    assert sets.tolist() == [0, obs]
    assert probs.tolist() == [pytest.approx(0.1), pytest.approx(0.9)]
    assert m.task == "G F Base1 & G F Base2 & G F Base3 & G !Obs"


def test_case3_task():
    m = load_model(EXAMPLES / "case3.toml")
    assert m.task.endswith("G(Sply -> X(!Sply U (Base1 | Base2 | Base3)))")
    assert m.props == ("Base1", "Base2", "Base3", "Obs", "Sply")


@pytest.mark.parametrize("k, states", [(3, 225), (5, 625), (8, 1600)])
def test_case2_refined_like_table1(k, states):
    m = load_grid_toml(EXAMPLES / "case2.toml", refine=k)
    assert m.num_states == states
    assert (m.grid.rows, m.grid.cols) == (5 * k, 5 * k)
    assert m.state_names[m.initial] == f"r{4 * k}c0"  # top-left sub-cell of (4, 0)
    for s in range(m.num_states):
        r, c = int(m.grid.cell_row[s]), int(m.grid.cell_col[s])
        assert same_dist(label_dist(m, m.state_names[s]), CASE2.get((r // k, c // k), {E: 1.0}))


OFFICE_ROOMS = ["S0", "S2", "S3", "S5", "S7", "S9"]


def test_office_model():
    m = load_model(EXAMPLES / "office.json")
    assert m.task == "G F S2 & G F S3 & G F S5 & G F S9 & G F S0 & G !Obs"
    assert set(m.state_names) == {"S0", "S1", "S2", "S3", "S5", "S6", "S7", "S8", "S9", "Obs"}
    for room in OFFICE_ROOMS:
        assert same_dist(label_dist(m, room), {fs(room): 0.9, E: 0.1})
    assert label_dist(m, "Obs") == {fs("Obs"): 1.0}
    for corridor in ("S1", "S6", "S8"):
        assert label_dist(m, corridor) == {fs(corridor): 1.0}
    # corridor -> room: 0.9 intended, 0.1 the next room in the corridor's order
    assert successors(m, "S1", "go_S0") == {"S0": 0.9, "S3": 0.1}
    assert successors(m, "S1", "go_S3") == {"S3": 0.9, "S2": 0.1}
    assert successors(m, "S1", "go_S2") == {"S2": 0.9, "S5": 0.1}
    assert successors(m, "S1", "go_S5") == {"S2": 0.1, "S5": 0.9}
    assert successors(m, "S8", "go_S0") == {"S0": 0.9, "S7": 0.1}
    assert successors(m, "S8", "go_S7") == {"S7": 0.9, "S9": 0.1}
    assert successors(m, "S8", "go_S9") == {"S7": 0.1, "S9": 0.9}
    # corridor -> corridor: 1.0, except out of S6 (which lies along Obs)
    assert successors(m, "S1", "go_S6") == {"S6": 1.0}
    assert successors(m, "S8", "go_S6") == {"S6": 1.0}
    assert successors(m, "S6", "go_S1") == {"S1": 0.9, "Obs": 0.1}
    assert successors(m, "S6", "go_S8") == {"S8": 0.9, "Obs": 0.1}
    # rooms are left with probability 1
    assert m.enabled_actions(m.state_names.index("S0")) == ["go_S1", "go_S8"]
    assert successors(m, "S0", "go_S8") == {"S8": 1.0}
    assert successors(m, "S9", "go_S8") == {"S8": 1.0}
    assert m.enabled_actions(m.state_names.index("Obs")) == ["go_S6"]


def test_office_obs_only_reachable_through_s6():
    """Pmax = 1 needs a way round Obs: only S6 (and Obs itself) lead into Obs."""
    m = load_model(EXAMPLES / "office.json")
    obs = m.state_names.index("Obs")
    into_obs = set()
    for s in range(m.num_states):
        for c in m.choices(s):
            if obs in m.successors(c)[0]:
                into_obs.add(m.state_names[s])
    assert into_obs == {"S6"}
    # without S6 every room is still reachable from S0 (graph search over all actions)
    s6 = m.state_names.index("S6")
    seen, todo = {m.initial}, [m.initial]
    while todo:
        s = todo.pop()
        for c in m.choices(s):
            for t in m.successors(c)[0]:
                if int(t) != s6 and int(t) not in seen:
                    seen.add(int(t))
                    todo.append(int(t))
    assert {m.state_names[s] for s in seen} == set(OFFICE_ROOMS) | {"S1", "S8"}


def test_refined_case3_motion_matches_reference():
    m = load_grid_toml(EXAMPLES / "case3.toml", refine=2)
    g = m.grid
    for s in range(0, m.num_states, 7):
        r, c = int(g.cell_row[s]), int(g.cell_col[s])
        for a in "NSEWR":
            ref = reference_motion(10, 10, set(), 0.1, r, c, a)
            assert same_dist(successors(m, m.state_names[s], a), ref)
