"""The suite's stress origin (benchmarks/suite.py, benchmarks/stress_tasks.py): seeded,
every family present with Pmax > 0 (equal to Storm's), each family's defining property
checked on its models, the probability floors against a loop over the model, and the
existing origins untouched by it."""

from __future__ import annotations

import inspect
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from ltlrl.analysis import max_probability
from ltlrl.models import PLMDP
from ltlrl.models.builder import build_plmdp

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))
import stress_tasks  # noqa: E402
import suite  # noqa: E402

PER_FAMILY = 2


@pytest.fixture(scope="module")
def tasks() -> list[suite.Task]:
    return suite.stress_tasks(0, per_family=PER_FAMILY)


def _family(tasks: list[suite.Task], family: str) -> list[suite.Task]:
    return [t for t in tasks if t.family == family]


def _arrays(m: PLMDP) -> list[np.ndarray]:
    return [m.choice_ptr, m.choice_action, m.trans_next, m.trans_prob, m.label_set, m.label_prob]


def _restricted(m: PLMDP, state: int, keep: int) -> PLMDP:
    """``m`` with only the choice of action ``keep`` left at ``state``."""
    choices = []
    for s in range(m.num_states):
        sc = []
        for c in m.choices(s):
            a = int(m.choice_action[c])
            if s != state or a == keep:
                nxt, p = m.successors(c)
                sc.append((a, dict(zip(nxt.tolist(), p.tolist()))))
        choices.append(sc)
    labels = [dict(zip(*(x.tolist() for x in m.labels(s)))) for s in range(m.num_states)]
    out = build_plmdp(m.state_names, m.action_names, m.initial, choices, m.props, labels)
    out.validate()
    return out


def test_generation_is_deterministic_for_a_seed(tasks):
    again = suite.stress_tasks(0, per_family=1)
    first = [t for t in tasks if t.name.endswith("/0")]
    assert [t.name for t in again] == [t.name for t in first]
    for a, b in zip(first, again):
        assert a.pmax == b.pmax and a.task == b.task
        for x, y in zip(_arrays(a.model), _arrays(b.model)):
            assert np.array_equal(x, y)
    other = suite.stress_tasks(1, per_family=1, families=["lock", "near-tie"])
    mine = [t for t in tasks if t.name in {o.name for o in other}]
    assert any(
        not all(np.array_equal(x, y) for x, y in zip(_arrays(a.model), _arrays(b.model)))
        for a, b in zip(mine, other)
    )


def test_every_family_yields_its_tasks_with_positive_pmax(tasks):
    assert [t.name for t in tasks] == [
        f"stress/{f}/{i}" for f in stress_tasks.STRESS_FAMILIES for i in range(PER_FAMILY)
    ]
    for t in tasks:
        assert t.origin == "stress"
        assert t.task == stress_tasks.STRESS_FAMILIES[t.family].tasks[int(t.name[-1])]
        assert 0 < t.pmax <= 1 + 1e-9
        assert 0 < t.product_states <= suite.MAX_PRODUCT_STATES
        assert t.pmax == pytest.approx(max_probability(t.model, t.task).pmax, abs=1e-9)


@pytest.mark.parametrize("family", list(stress_tasks.STRESS_FAMILIES))
def test_pmax_agrees_with_storm(tasks, family):
    pytest.importorskip("stormpy")
    from tests.storm_oracle import storm_pmax

    t = min(_family(tasks, family), key=lambda t: t.product_states)
    assert t.pmax == pytest.approx(storm_pmax(t.model, t.task), abs=1e-6)


def test_probability_floors_are_the_least_positive_probabilities(tasks):
    for t in tasks:
        m = t.model
        atoms = set(suite._atoms(t.task))
        proj: list[dict[frozenset, float]] = []
        for s in range(m.num_states):
            d: dict[frozenset, float] = {}
            for mask, p in zip(*m.labels(s)):
                key = m.label_names(int(mask)) & atoms
                d[key] = d.get(key, 0.0) + float(p)
            proj.append(d)
        least_label = [min(d.values()) for d in proj]
        joint = min(
            float(p) * least_label[int(s2)]
            for c in range(m.num_choices)
            for s2, p in zip(*m.successors(c))
        )
        floor = suite.probability_floor(t)
        engine = float(min(m.trans_prob.min(), m.label_prob.min()))  # sweep's true_p_min
        assert floor["model"] == engine
        assert floor["task"] == pytest.approx(
            min(float(m.trans_prob.min()), min(least_label)), rel=1e-12
        )
        assert floor["joint"] == pytest.approx(joint, rel=1e-12)
        assert floor["joint"] <= floor["task"] and floor["model"] <= floor["task"]


def test_small_prob_goals_are_entered_only_by_small_outcomes(tasks):
    for t in _family(tasks, "small-prob"):
        m = t.model
        goal = {s for s in range(m.num_states) if m.label_set[m.label_ptr[s]] & 1}  # "a"
        assert goal
        into = [
            float(p)
            for s in range(m.num_states)
            for c in m.choices(s)
            for s2, p in zip(*m.successors(c))
            if int(s2) in goal and s not in goal
        ]
        assert into and all(0.01 <= p <= 0.05 for p in into)
        assert t.pmax < 1.0


def test_rare_labels_hold_with_small_probability(tasks):
    for t in _family(tasks, "rare-label"):
        m = t.model
        for atom in set(suite._atoms(t.task)) - {"u"}:
            bit = 1 << m.props.index(atom)
            probs = [
                float(sum(p for mask, p in zip(*m.labels(s)) if mask & bit))
                for s in range(m.num_states)
            ]
            seen = [p for p in probs if p > 0]
            assert seen and all(0.02 <= p <= 0.1 for p in seen)


def test_large_grids_have_three_or_four_goals(tasks):
    for t in _family(tasks, "large-grid"):
        assert 15 <= t.model.grid.rows <= 30 and 15 <= t.model.grid.cols <= 30
        assert len(set(suite._atoms(t.task)) - {"u"}) in (3, 4)


def test_many_actions_and_sparse_large_sizes(tasks):
    for t in _family(tasks, "many-actions"):
        per_state = np.diff(t.model.choice_ptr)
        assert per_state.min() >= 12 and per_state.max() <= 20
    for t in _family(tasks, "sparse-large"):
        assert 200 <= t.model.num_states <= 2000
        assert np.diff(t.model.choice_ptr).max() <= 4


def test_near_tie_routes_differ_by_one_to_two_percent(tasks):
    for t in _family(tasks, "near-tie"):
        m = t.model
        routes = [max_probability(_restricted(m, m.initial, a), t.task).pmax for a in (0, 1)]
        gap = 1.0 - min(routes) / max(routes)
        assert stress_tasks.NEAR_TIE_GAP[0] - 1e-9 <= gap <= stress_tasks.NEAR_TIE_GAP[1] + 1e-9
        assert max(routes) == pytest.approx(t.pmax, abs=1e-9)
        assert min(routes) < suite.SUCCESS_RATIO * t.pmax  # the wrong route fails the bar


def test_lock_needs_its_key_at_every_state(tasks):
    for t in _family(tasks, "lock"):
        m = t.model
        assert t.pmax == pytest.approx(1.0, abs=1e-9)
        length = m.num_states - 2
        for s in (0, length // 2, length - 1):
            keys = []
            for c in m.choices(s):
                nxt, _ = m.successors(c)
                if s + 1 in nxt.tolist():
                    keys.append(int(m.choice_action[c]))
            assert len(keys) == 1 and m.num_choices // m.num_states >= 1
            wrong = next(int(a) for a in m.choice_action[m.choices(s)] if int(a) != keys[0])
            assert max_probability(_restricted(m, s, wrong), t.task).pmax < t.pmax - 0.5
            assert max_probability(_restricted(m, s, keys[0]), t.task).pmax == pytest.approx(
                t.pmax, abs=1e-9
            )


def test_noisy_props_cells_draw_16_to_64_noise_labels_over_a_small_task(tasks):
    for t in _family(tasks, "noisy-props"):
        m = t.model
        atoms = set(suite._atoms(t.task))
        noise = [p for p in m.props if p not in atoms]
        assert 4 <= len(noise) <= 6 and len(atoms) <= 3
        bits = sum(1 << m.props.index(p) for p in noise)
        for s in range(m.num_states):
            masks, probs = m.labels(s)
            assert len({int(x) & bits for x in masks}) == 2 ** len(noise)
            assert 16 <= len(masks)
        assert suite.probability_floor(t)["task"] > suite.probability_floor(t)["model"]


def test_existing_origins_are_unchanged_by_the_stress_origin():
    """The stress origin comes last (the origins' indices seed the streams) and is not in
    the default suite; the random tasks are those of the committed suite results (names,
    Pmax, sizes)."""
    assert suite.ORIGINS == ("grid", "random", "bundled", "mungojerrie", "stress")
    assert inspect.signature(suite.generate).parameters["stress"].default is False
    committed = json.loads((ROOT / "benchmarks" / "results" / "suite_model_based.json").read_text())
    want = {r["name"]: r for r in committed["tasks"] if r["origin"] == "random"}
    have = suite._generated(0, "random", suite.RANDOMS_PER_FAMILY, suite.random_plmdp)
    assert want and [t.name for t in have if t.name in want] == list(want)
    for t in have:
        if t.name in want:
            w = want[t.name]
            assert (t.model.num_states, t.product_states) == (w["states"], w["product_states"])
            assert t.pmax == pytest.approx(w["pmax"], abs=1e-9)


def test_the_command_line_lists_the_stress_origin(capsys):
    assert suite.main(["--origin", "stress", "--family", "lock", "--list"]) == 0
    out = capsys.readouterr().out
    assert "selected 4" in out
    for i in range(suite.STRESS_PER_FAMILY):
        assert f"stress/lock/{i}" in out
    assert "stress/near-tie/0" not in out


def test_certificates_split_by_the_joint_floor(capsys):
    def run(p_min_joint: float, lower: float) -> dict:
        return {
            "lower_bound": lower,
            "upper_bound": 1.0,
            "probability": 0.6,
            "pmax": 0.6,
            "p_min": 0.01,
            "true_p_min": 0.02,
            "p_min_joint": p_min_joint,
            "success": True,
            "recipe": "bounded",
        }

    out = suite.certificates([run(0.001, 0.7), run(0.001, 0.5), run(0.02, 0.59)])
    holds, low, high = (f"bounded: {k}" for k in ("p_min holds", "joint < p_min", "joint >= p_min"))
    assert out[holds]["runs"] == 3 and out[holds]["lower_violations"] == 1
    assert (out[low]["runs"], out[low]["lower_violations"]) == (2, 1)
    assert (out[high]["runs"], out[high]["lower_violations"]) == (1, 0)
    assert "bounded: joint < p_min" in capsys.readouterr().out
