"""The simulator samples p_S and p_L exactly (frequencies against the model)."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from ltlrl.learning import Simulator
from ltlrl.models import load_model

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _joint(model, c, labels):
    """Exact P(s', label index) after choice c."""
    out = {}
    nxt, pr = model.successors(c)
    for t, p in zip(nxt.tolist(), pr.tolist()):
        ls, lp = model.labels(t)
        for lab, q in zip(ls.tolist(), lp.tolist()):
            key = (t, int(np.searchsorted(labels, lab)))
            out[key] = out.get(key, 0.0) + p * q
    return out


def test_step_frequencies_match_the_model():
    m = load_model(EXAMPLES / "case2.toml")
    sim = Simulator(m)
    rs = Simulator.rng(5)
    s = m.state_names.index("r1c2")  # E leads to the Obs 0.9 cell (1,3)
    c = int(m.choice_ptr[s]) + m.enabled_actions(s).index("E")
    exact = _joint(m, c, sim.labels)
    assert len(exact) == 4  # (1,3) with and without Obs, slips to (0,2) and (2,2)
    n = 200_000
    counts = {}
    for _ in range(n):
        key = sim.step(c, rs)
        counts[key] = counts.get(key, 0) + 1
    assert set(counts) == set(exact)
    for key, p in exact.items():
        assert abs(counts[key] / n - p) < 4 * np.sqrt(p * (1 - p) / n) + 1e-9


def test_reset_draws_the_initial_label():
    m = load_model(EXAMPLES / "office.json")  # S0 holds with 0.9, {} with 0.1
    sim = Simulator(m)
    rs = Simulator.rng(0)
    s0_label = int(np.searchsorted(sim.labels, 1 << m.props.index("S0")))
    draws = [sim.reset(rs) for _ in range(50_000)]
    assert {s for s, _ in draws} == {m.initial}
    frac = np.mean([li == s0_label for _, li in draws])
    assert abs(frac - 0.9) < 0.006


def test_fixed_initial_label_and_errors():
    m = load_model(EXAMPLES / "office.json")
    fixed = dataclasses.replace(m, initial_label=0)
    sim = Simulator(fixed)
    rs = Simulator.rng(0)
    assert {sim.reset(rs) for _ in range(100)} == {(m.initial, 0)}
    with pytest.raises(ValueError):
        sim.step(m.num_choices, rs)
    with pytest.raises(ValueError, match="alphabet"):
        Simulator(m, labels=np.array([0]))
