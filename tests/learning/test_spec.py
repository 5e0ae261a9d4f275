"""The learner's structure agrees with the exact EP-MDP (keys, automaton steps, jumps)."""

from pathlib import Path

import numpy as np
import pytest

from ltlrl import translate
from ltlrl.learning import LearnerSpec, ProductMap
from ltlrl.models import load_model
from ltlrl.product import EPSILON, build_product

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
NAMES = ["example1.json", "case1.toml", "case2.toml", "case3.toml", "office.json"]


@pytest.fixture(scope="module", params=NAMES)
def built(request):
    m = load_model(EXAMPLES / request.param)
    aut = translate(m.task)
    return m, LearnerSpec.build(m, aut), build_product(m, aut)


def test_keys_round_trip(built):
    _, spec, _ = built
    keys = np.arange(spec.num_keys)
    assert np.array_equal(spec.encode(*spec.decode(keys)), keys)


def test_automaton_steps_match_the_product(built):
    m, spec, p = built
    L, NT = spec.num_labels, spec.num_frontiers
    owner = p.choice_state()
    for c in range(p.num_choices):
        x = owner[c]
        if x == p.sink:
            continue
        s, q, T = int(p.state_s[x]), int(p.state_q[x]), int(p.state_T[x])
        li = spec.label_index(int(p.state_label[x]))
        succ = p.trans_next[p.trans_ptr[c]:p.trans_ptr[c + 1]]
        if p.choice_action[c] == EPSILON:
            k = c - p.choice_ptr[x] - spec.num_actions(s, q)[0]
            nqt = int(spec.qt_jump[spec.qt_jump_ptr[q * NT + T] + k])
            assert nqt == int(p.choice_jump[c]) * NT + T
            assert not p.choice_accepting[c]
            continue
        step = spec.automaton_step(q, T, li)
        if step is None:
            assert list(succ) == [p.sink]
            continue
        q2, T2, acc = step
        assert acc == bool(p.choice_accepting[c])
        assert set(p.state_q[succ].tolist()) == {q2}
        assert set(p.state_T[succ].tolist()) == {T2}
        assert int(spec.qt_next[(q * NT + T) * L + li]) == q2 * NT + T2


def test_reachable_pairs_cover_the_product(built):
    _, spec, p = built
    real = p.state_s >= 0
    qt = set((p.state_q[real] * spec.num_frontiers + p.state_T[real]).tolist())
    assert qt <= set(spec.reachable_qt.tolist())
    assert spec.initial_qt in spec.reachable_qt


def test_product_map_matches_choice_order(built):
    _, spec, p = built
    pm = ProductMap(spec, p)
    real = p.state_s >= 0
    assert (pm.keys[real] >= 0).all() and len(set(pm.keys[real].tolist())) == real.sum()
    assert np.array_equal(pm.policy(np.zeros(spec.num_keys, dtype=np.int64)),
                          p.choice_ptr[:-1])
    # The last row entry of every key is the last choice of its product state.
    nA = np.diff(spec.choice_ptr)[np.maximum(p.state_s, 0)]
    nJ = np.diff(spec.jump_ptr)[np.maximum(p.state_q, 0)]
    last = np.zeros(spec.num_keys, dtype=np.int64)
    last[pm.keys[real]] = (nA + nJ - 1)[real]
    assert np.array_equal(pm.policy(last)[real], p.choice_ptr[1:][real] - 1)


def test_table_too_large_is_refused(monkeypatch):
    import ltlrl.learning.spec as spec_mod

    m = load_model(EXAMPLES / "case2.toml")
    monkeypatch.setattr(spec_mod, "MAX_TABLE_ENTRIES", 100)
    with pytest.raises(ValueError, match="dense Q-table"):
        LearnerSpec.build(m, translate(m.task))
