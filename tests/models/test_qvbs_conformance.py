"""PRISM conformance with Storm on the QVBS models (small parameterisations; the full
sizes are in benchmarks/check_vs_storm.py): reachable states, choices, transitions and
Pmax of the README's LTL tasks equal to Storm's."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

stormpy = pytest.importorskip("stormpy")

from ltlrl.analysis import max_probability  # noqa: E402
from ltlrl.models.prism import load_prism  # noqa: E402

QVBS = Path(__file__).resolve().parents[3] / "shared" / "data" / "qvbs"

CASES = [
    ("consensus.4-4", "N=2,K=2", "F (finished & !agree)", 'F ("finished" & !"agree")'),
    ("consensus.4-4", "N=2,K=2", "G F finished", 'G F "finished"'),
    (
        "csma.4-2",
        "K=1",
        "!collision_max_backoff U all_delivered",
        '!"collision_max_backoff" U "all_delivered"',
    ),
    ("firewire.false-36-800", "delay=3,deadline=200", "F done", 'F "done"'),
    ("wlan.4-0", "MAX_BACKOFF=1", "F target", 'F "target"'),
    ("zeroconf.1000-8-false", "K=1", "F target", 'F "target"'),
]


def storm_program(name: str, constants: str, tmp_path: Path):
    """Storm's own parse of a copy of the file with the constants' values edited in."""
    text = (QVBS / name / "model.prism").read_text()
    for part in constants.split(","):
        const, value = part.split("=")
        pattern = rf"(const\s+(?:int|double|bool)\s+{const}\s*=)[^;]*;"
        text, n = re.subn(pattern, rf"\g<1>{value};", text)
        assert n == 1, const
    path = tmp_path / "model.prism"
    path.write_text(text)
    return stormpy.parse_prism_program(str(path))


def full_build(program):
    """Storm's whole reachable state space (no property: nothing is cut)."""
    options = stormpy.BuilderOptions()
    options.set_build_all_labels()
    return stormpy.build_model(program, options=options)


@pytest.mark.parametrize(("name", "constants", "task", "storm_task"), CASES)
def test_counts_and_values_equal_storms(tmp_path, name, constants, task, storm_task):
    if not (QVBS / name / "model.prism").is_file():
        pytest.skip("shared QVBS models not available")
    ours = load_prism(QVBS / name / "model.prism", constants)
    program = storm_program(name, constants, tmp_path)
    storm = full_build(program)
    assert (ours.num_states, ours.num_choices, len(ours.trans_next)) == (
        storm.nr_states,
        storm.nr_choices,
        storm.nr_transitions,
    )
    for i, prop in enumerate(ours.props):
        states = np.flatnonzero(ours.label_set >> i & 1)
        np.testing.assert_array_equal(states, list(storm.labeling.get_states(prop)))
    props = stormpy.parse_properties(f"Pmax=? [ {storm_task} ]", program)
    checked = stormpy.build_model(program, props)
    value = stormpy.model_checking(checked, props[0]).get_value(checked.initial_states[0])
    assert max_probability(ours, task).pmax == pytest.approx(value, rel=1e-6, abs=1e-9)


TERMINAL = """mdp
module m
  x : [0..3] init 0;
  [a] x=0 -> 0.5:(x'=1) + 0.5:(x'=2);
  [b] x=1 -> (x'=3);
  [c] x=2 -> (x'=0);
  [d] x=3 -> (x'=3);
endmodule
label "target" = x=1;
"""


def test_storm_given_a_property_cuts_at_its_target_states(tmp_path):
    """Why Storm 2.0 counts 307,523 states for pnueli-zuck.5 where ltlrl and mcsta count
    397,435: Storm's builder, given ``P=? [F "target"]``, makes the target states
    terminal (it does not explore past them; sound for that property). ltlrl builds the
    whole reachable state space, as mcsta does, since an LTL task may look past the
    target. Same value either way."""
    path = tmp_path / "t.prism"
    path.write_text(TERMINAL)
    ours = load_prism(path)
    program = stormpy.parse_prism_program(str(path))
    props = stormpy.parse_properties('Pmax=? [ F "target" ]', program)
    cut = stormpy.build_model(program, props)
    assert ours.num_states == full_build(program).nr_states == 4
    assert cut.nr_states == 3  # x=3 is only reachable past the target x=1
    value = stormpy.model_checking(cut, props[0]).get_value(cut.initial_states[0])
    assert max_probability(ours, "F target").pmax == pytest.approx(value) == pytest.approx(1.0)
