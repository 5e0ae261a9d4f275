"""The learner's structure agrees with the exact EP-MDP (keys, automaton steps, jumps)."""

from pathlib import Path

import numpy as np
import pytest

from ltlrl import translate
from ltlrl.learning import LearnerSpec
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
        succ = p.trans_next[p.trans_ptr[c] : p.trans_ptr[c + 1]]
        if p.choice_action[c] == EPSILON:
            k = c - p.choice_ptr[x] - spec.num_actions(s, q)[0]
            nqt = int(spec.embedded.qt_jump[spec.embedded.qt_jump_ptr[q * NT + T] + k])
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
        assert int(spec.embedded.qt_next[(q * NT + T) * L + li]) == q2 * NT + T2


def test_reachable_pairs_cover_the_product(built):
    _, spec, p = built
    real = p.state_s >= 0
    qt = set((p.state_q[real] * spec.num_frontiers + p.state_T[real]).tolist())
    assert qt <= set(spec.reachable_qt.tolist())
    assert spec.initial_qt in spec.reachable_qt


def test_product_keys_and_choices_are_the_learners_rows(built):
    """One key encoding and one choice order: product state x is the learner's key
    ``state_key[x]``, and its choices are that key's row entries, in order (MDP actions in
    ``choice_ptr`` order, then the jumps of q)."""
    _, spec, p = built
    real = p.state_s >= 0
    key = p.state_key
    assert (key[~real] == -1).all()
    s, li, q, T = spec.decode(key[real])
    assert np.array_equal(s, p.state_s[real]) and np.array_equal(q, p.state_q[real])
    assert np.array_equal(T, p.state_T[real])
    assert np.array_equal(spec.labels[li], p.state_label[real])
    assert len(set(key[real].tolist())) == real.sum()
    assert spec.fits(p)
    for x in np.nonzero(real)[0].tolist():
        sx, qx = int(p.state_s[x]), int(p.state_q[x])
        nA, nJ = spec.num_actions(sx, qx)
        choices = range(p.choice_ptr[x], p.choice_ptr[x + 1])
        assert len(choices) == nA + nJ
        for u, c in enumerate(choices):
            if u < nA:
                assert p.choice_action[c] == spec.choice_action[spec.choice_ptr[sx] + u]
            else:
                assert p.choice_action[c] == EPSILON
                assert p.choice_jump[c] == spec.jump_to[spec.jump_ptr[qx] + u - nA]
    assert np.array_equal(
        spec.product_policy(p, np.zeros(spec.num_keys, dtype=np.int64)), p.choice_ptr[:-1]
    )
    last = spec.row_widths() - 1
    assert np.array_equal(spec.product_policy(p, last)[real], p.choice_ptr[1:][real] - 1)


def test_product_of_another_structure_does_not_fit(built):
    model, spec, _ = built
    other = build_product(model, spec.automaton, frontier=False)
    assert not spec.fits(other)
    with pytest.raises(ValueError, match="not built over"):
        spec.product_policy(other, np.zeros(spec.num_keys, dtype=np.int64))


def test_table_too_large_is_refused(monkeypatch):
    import ltlrl.learning.spec as spec_mod

    m = load_model(EXAMPLES / "case2.toml")
    monkeypatch.setattr(spec_mod, "MAX_TABLE_ENTRIES", 100)
    with pytest.raises(ValueError, match="dense Q-table"):
        LearnerSpec.build(m, translate(m.task))
