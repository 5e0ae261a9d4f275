"""Storm's explicit DRN format (ltlrl.models.drn): reading, writing, against stormpy."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ltlrl.models import load_grid_toml, load_model
from ltlrl.models.drn import load_drn, write_drn
from ltlrl.models.errors import ModelError

ROOT = Path(__file__).resolve().parent.parent.parent

MDP_PROGRAM = """mdp
global g : [-3..2] init -3;
module m
  x : [0..5] init 0;
  b : bool init false;
  [a] x<5 -> 0.5:(x'=x+1) + 0.5:(b'=!b)&(g'=min(g+1,2));
  [a] x<5 -> 0.25:(x'=0) + 0.75:(x'=5);
  []  x=5 -> (x'=0);
  [go] x=5 & b -> 1/3:(x'=1) + 2/3:true;
endmodule
label "five" = x=5;
label "neg" = g<0;
"""

DTMC_PROGRAM = """dtmc
module m
  x : [0..2] init 0;
  [a] x=0 -> 0.5:(x'=1) + 0.5:(x'=2);
  [] x=1 -> (x'=0);
endmodule
label "one" = x=1;
"""

BAD = "@type: MDP\n@parameters\n\n@nr_states\n2\n@nr_choices\n2\n@model\n"
GOOD_BODY = "state 0 init\n\taction a\n\t\t1 : 1\nstate 1 goal\n\taction a\n\t\t1 : 1\n"


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def arrays(model):
    return (
        model.choice_ptr,
        model.trans_ptr,
        model.trans_next,
        model.trans_prob,
        model.choice_action,
    )


def state_labels(model) -> list[frozenset[str]]:
    return [model.label_names(int(m)) for m in model.label_set]


def test_reads_a_minimal_file(tmp_path):
    model = load_drn(write(tmp_path, "m.drn", BAD + GOOD_BODY))
    assert model.num_states == 2 and model.props == ("goal",)
    assert model.state_names == ("s0", "s1") and model.initial == 0
    assert model.action_names == ("a",)
    assert state_labels(model) == [frozenset(), frozenset({"goal"})]
    assert load_model(tmp_path / "m.drn").num_choices == 2


# ---------------------------------------------------------------------------------
# Against stormpy: Storm's own DRN export read back, and Storm reading our file
# ---------------------------------------------------------------------------------

stormpy = pytest.importorskip("stormpy")

from ltlrl.analysis import max_probability  # noqa: E402
from ltlrl.models.prism import load_prism  # noqa: E402


def storm_export(tmp_path: Path, program_text: str) -> tuple[Path, Path]:
    prism = write(tmp_path, "m.prism", program_text)
    program = stormpy.parse_prism_program(str(prism), prism_compatibility=True)
    options = stormpy.BuilderOptions()
    options.set_build_all_labels()
    options.set_build_choice_labels()
    options.set_build_state_valuations()
    model = stormpy.build_model(program, options=options)
    drn = tmp_path / "m.drn"
    stormpy.io.export_to_drn(model, str(drn))
    return prism, drn


def storm_pmax(model, formula: str) -> np.ndarray:
    prop = stormpy.parse_property(f"Pmax=? [ {formula} ]")
    result = stormpy.model_checking(model, prop, only_initial_states=False)
    return np.array([result.get_value(s) for s in range(model.nr_states)])


@pytest.mark.parametrize("program", [MDP_PROGRAM, DTMC_PROGRAM], ids=["mdp", "dtmc"])
def test_storm_export_reads_as_the_prism_model(tmp_path, program):
    prism, drn = storm_export(tmp_path, program)
    ours, theirs = load_drn(drn), load_prism(prism)
    for a, b in zip(arrays(ours), arrays(theirs)):
        if a.dtype.kind == "f":  # Storm writes 10 significant digits
            np.testing.assert_allclose(a, b, rtol=1e-9)
        else:
            np.testing.assert_array_equal(a, b)
    assert state_labels(ours) == state_labels(theirs)
    assert ours.initial == theirs.initial
    if program is MDP_PROGRAM:
        assert ours.action_names == theirs.action_names == ("a", "a#2", "tau", "go")
    storm = stormpy.build_model_from_drn(str(drn))
    assert (ours.num_states, ours.num_choices, len(ours.trans_next)) == (
        storm.nr_states,
        storm.nr_choices,
        storm.nr_transitions,
    )


def test_values_on_storms_export_equal_storms(tmp_path):
    _, drn = storm_export(tmp_path, MDP_PROGRAM)
    model = load_drn(drn)
    storm = storm_pmax(stormpy.build_model_from_drn(str(drn)), '(G F "five") & F "neg"')
    ours = max_probability(model, "G F five & F neg").pmax
    assert ours == pytest.approx(storm[model.initial], abs=1e-6)
    assert 0 < ours < 1 or ours == pytest.approx(1.0)


def test_written_file_reads_back_as_the_same_model(tmp_path):
    model = load_prism(write(tmp_path, "m.prism", MDP_PROGRAM))
    start = write_drn(model, tmp_path / "w.drn")
    assert start == {model.initial: 1.0}
    back = load_drn(tmp_path / "w.drn")
    for a, b in zip(arrays(back), arrays(model)):
        np.testing.assert_array_equal(a, b)
    assert state_labels(back) == state_labels(model)
    assert back.action_names == model.action_names
    storm = stormpy.build_model_from_drn(str(tmp_path / "w.drn"))
    assert (storm.nr_states, storm.nr_choices, storm.nr_transitions) == (
        model.num_states,
        model.num_choices,
        len(model.trans_next),
    )


@pytest.mark.parametrize(
    ("source", "task"),
    [
        ("case2.toml", "G F Base1 & G F Base2 & G F Base3 & G !Obs"),
        ("case1.toml", None),
        ("example1.json", None),
    ],
)
def test_storm_pmax_on_the_written_grid_equals_ltlrl(tmp_path, source, task):
    """Probabilistic labels: the (state, label) expansion; Pmax from the initial state is
    the weighted sum over the initial pairs."""
    sys.path.insert(0, str(ROOT / "tests"))
    from storm_oracle import to_storm_ltl

    path = ROOT / "examples" / source
    model = load_grid_toml(path) if source.endswith(".toml") else load_model(path)
    task = task or model.task
    assert len(np.unique(model.label_set)) > 1
    start = write_drn(model, tmp_path / "g.drn")
    values = storm_pmax(stormpy.build_model_from_drn(str(tmp_path / "g.drn")), to_storm_ltl(task))
    storm = sum(w * values[k] for k, w in start.items())
    assert max_probability(model, task).pmax == pytest.approx(storm, abs=1e-6)


def test_cli_check_reads_drn(tmp_path):
    _, drn = storm_export(tmp_path, MDP_PROGRAM)
    out = subprocess.run(
        [sys.executable, "-m", "ltlrl", "check", str(drn), "--ltl", "F five", "--json"],
        capture_output=True,
        text=True,
        env={"PYTHONPATH": str(ROOT / "src"), "PATH": "/usr/bin:/bin"},
        check=True,
    )
    storm = storm_pmax(stormpy.build_model_from_drn(str(drn)), 'F "five"')
    assert json.loads(out.stdout)["pmax"] == pytest.approx(storm[0], abs=1e-6)


# ---------------------------------------------------------------------------------
# Bad files: one line naming the file and the line
# ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("@type: CTMC\n", r"line 1: model type 'CTMC' is not supported \(only MDP and DTMC\)"),
        ("@type: MDP\n@frobnicate\n", r"line 2: unexpected line '@frobnicate'"),
        ("@type: MDP\n@parameters\np q\n", r"line 3: parametric models are not supported"),
        ("@type: MDP\n@nr_states\nmany\n", r"line 3: @nr_states: expected a number, got 'many'"),
        ("@type: MDP\n@parameters\n\n@nr_states\n2\n", r"line 5: no @model section"),
        ("@parameters\n\n@nr_states\n1\n@model\n", r"line 5: @type must come before @model"),
        (
            BAD + "state 0 init\n\taction a\n\t\t1 : 1\n",
            r"line 11: @nr_states says 2 states, the model has 1",
        ),
        (
            BAD + "state 0 init\nstate 1\n\taction a\n\t\t1 : 1\n",
            r"line 10: the state before has no action",
        ),
        (
            BAD + "state 0 init\n\taction a\n\taction b\n\t\t1 : 1\n",
            r"line 11: the action before has no transition",
        ),
        (
            BAD + "state 0 init\n\t\t1 : 1\n",
            r"line 10: a transition before any action of its state",
        ),
        (
            BAD + "state 0 init\n\taction a\n\t\t1 : 1\nstate 1\n\taction a\n\t\t7 : 1\n",
            r"line 14: target state 7 does not exist \(S=2\)",
        ),
        (
            BAD + "state 0 init\n\taction a\n\t\t1 : 0.5\nstate 1\n\taction a\n\t\t1 : 1\n",
            r"line 10: probabilities sum to 0.5, not 1",
        ),
        (
            BAD + "state 0 init\n\taction a\n\t\t1 : half\nstate 1\n\taction a\n\t\t1 : 1\n",
            r"line 11: bad probability 'half'",
        ),
        (
            BAD + "state 0 init\n\taction a\n\t\t1 - 1\nstate 1\n\taction a\n\t\t1 : 1\n",
            r"line 11: expected '<target> : <probability>'",
        ),
        (
            BAD + "state 0 init\n\taction a\n\t\t1 : 1\nstate 5\n\taction a\n\t\t1 : 1\n",
            r"line 12: expected state 1, got 5",
        ),
        (
            BAD + "state 0\n\taction a\n\t\t1 : 1\nstate 1\n\taction a\n\t\t1 : 1\n",
            r"line 9: the model has 0 initial states \(label 'init'\)",
        ),
        (
            BAD + "state 0 init\n\taction a\n\t\t1 : 1\nhello\n",
            r"line 12: expected 'state', '\\taction' or",
        ),
        (
            BAD + GOOD_BODY.replace("1 : 1\n", "1 : 2\n", 1),
            r"line 11: probability 2.0 outside \(0, 1\]",
        ),
    ],
)
def test_bad_files_fail_in_one_line(tmp_path, text, message):
    path = write(tmp_path, "bad.drn", text)
    with pytest.raises(ModelError, match=rf"^{tmp_path}/bad.drn: {message}") as err:
        load_drn(path)
    assert "\n" not in str(err.value)


def test_fractions_and_repeated_targets(tmp_path):
    body = (
        "state 0 init\n\taction a\n\t\t1 : 1/3\n  \n// a comment\n\t\t1 : 2/3\n"
        "state 1 goal\n\taction a\n\t\t1 : 1\n"
    )
    model = load_drn(write(tmp_path, "f.drn", BAD + body))
    np.testing.assert_array_equal(model.trans_next, [1, 1])
    np.testing.assert_allclose(model.trans_prob, [1.0, 1.0])


def test_a_fixed_first_label_the_state_never_draws_gets_its_own_pair(tmp_path):
    import dataclasses

    sys.path.insert(0, str(ROOT / "tests"))
    from storm_oracle import to_storm_ltl

    model = load_grid_toml(ROOT / "examples" / "case2.toml")
    lo, hi = model.label_ptr[model.initial], model.label_ptr[model.initial + 1]
    drawn = set(model.label_set[lo:hi].tolist())
    obs = 1 << model.props.index("Obs")
    assert obs not in drawn  # the start cell is never an obstacle
    fixed = dataclasses.replace(model, initial_label=obs)
    start = write_drn(fixed, tmp_path / "f.drn")
    assert list(start.values()) == [1.0] and next(iter(start)) == len(model.label_set)
    task = "F Base1 & G !Obs"  # already violated by the first label
    storm = stormpy.build_model_from_drn(str(tmp_path / "f.drn"))
    values = storm_pmax(storm, to_storm_ltl(task))
    assert max_probability(fixed, task).pmax == pytest.approx(values[next(iter(start))]) == 0.0
    task = "F Base1"
    values = storm_pmax(storm, to_storm_ltl(task))
    ours = max_probability(fixed, task).pmax
    assert ours == pytest.approx(values[next(iter(start))], abs=1e-6) and ours > 0.5


def test_reserved_and_unwritable_names_are_refused(tmp_path):
    import dataclasses

    model = load_grid_toml(ROOT / "examples" / "case2.toml")
    renamed = dataclasses.replace(model, props=("init",) + model.props[1:])
    with pytest.raises(ModelError, match=r"^proposition 'init' is reserved in DRN$"):
        write_drn(renamed, tmp_path / "x.drn")
    spaced = dataclasses.replace(model, action_names=("go north",) + model.action_names[1:])
    with pytest.raises(ModelError, match=r"action 'go north' cannot be written to DRN"):
        write_drn(spaced, tmp_path / "x.drn")
    assert not (tmp_path / "x.drn").exists()
