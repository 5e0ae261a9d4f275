"""The ``ltlrl`` command: outputs, JSON contract, and clean errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from ltlrl.automata import read_hoa, translate
from ltlrl.cli import main

ROOT = Path(__file__).resolve().parents[1]


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_translate_json_has_the_contract_fields(capsys):
    code, out, err = run(
        capsys, "translate", "G F Base1 & G F Base2 & G F Base3 & G !Obs", "--json"
    )
    assert code == 0 and err == ""
    data = json.loads(out)
    for key in ("states", "initial_states", "jumps", "acceptance_sets", "eps_free_states"):
        assert key in data
    assert data["acceptance_sets"] == 3
    assert data["aps"] == ["Base1", "Base2", "Base3", "Obs"]
    stats = translate("G F Base1 & G F Base2 & G F Base3 & G !Obs").stats()
    assert {k: data[k] for k in stats} == stats


def test_translate_formats(capsys):
    code, hoa, _ = run(capsys, "translate", "G(a -> F b)", "--format", "hoa")
    assert code == 0 and hoa.startswith("HOA: v1")
    aut = read_hoa(hoa)
    assert aut.num_states == translate("G(a -> F b)").num_states
    code, dot, _ = run(capsys, "translate", "G(a -> F b)", "--format", "dot")
    assert code == 0 and dot.startswith("digraph") and "style=dashed" in dot
    code, text, _ = run(capsys, "translate", "G(a -> F b)")
    assert code == 0 and "epsilon-free states: 4" in text


def test_bundled_example_file(capsys):
    code, out, _ = run(capsys, "translate", str(ROOT / "examples" / "case3.ltl"), "--json")
    assert code == 0
    data = json.loads(out)
    assert data["acceptance_sets"] == 3 and "Sply" in data["aps"]


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["translate", "G F a &"], "found end of input at position 8"),
        (["translate", "a $ b"], "unexpected character"),
        (["translate", "(a"], "expected ')'"),
        (["translate", "missing.ltl"], "no such formula file"),
        (["translate", "a", "--format", "png"], "invalid choice"),
        (["translate", " & ".join(f"G F p{i}" for i in range(20))], "at most 16"),
    ],
)
def test_bad_input_exits_2_with_one_line(argv, needle):
    proc = subprocess.run(
        [sys.executable, "-m", "ltlrl", *argv],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={"PYTHONPATH": str(ROOT / "src")},
    )
    assert proc.returncode == 2
    assert proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert needle in lines[0]


CASE1_TABLE = [[1, 1, 0, 1], [1, 1, 0.9, 1], [1, 1, 0, 1], [1, 1, 1, 1], [1, 0, 0.9, 0]]


@pytest.mark.parametrize(
    "name", ["example1.json", "case1.toml", "case2.toml", "case3.toml", "office.json"]
)
def test_check_bundled_examples_reach_one(capsys, name):
    code, out, err = run(capsys, "check", str(ROOT / "examples" / name), "--json")
    assert code == 0, err
    data = json.loads(out)
    for key in ("pmax", "product_states", "automaton_states", "acceptance_sets", "seconds"):
        assert key in data
    assert data["pmax"] == pytest.approx(1.0, abs=1e-9)


def test_check_each_state_reproduces_case1_table(capsys):
    code, out, _ = run(
        capsys, "check", str(ROOT / "examples" / "case1.toml"), "--json", "--each-state"
    )
    assert code == 0
    each = json.loads(out)["each_state"]
    for r, row in enumerate(CASE1_TABLE):
        for c, v in enumerate(row):
            assert each[f"r{r}c{c}"] == pytest.approx(v, abs=1e-9), (r, c)
    code, text, _ = run(capsys, "check", str(ROOT / "examples" / "case1.toml"), "--each-state")
    assert "row 0 at the top" in text and "0.9" in text


def test_check_with_explicit_task(capsys):
    code, out, _ = run(
        capsys, "check", str(ROOT / "examples" / "case1.toml"), "--ltl", "G !u & F t", "--json"
    )
    assert code == 0 and json.loads(out)["pmax"] == pytest.approx(1.0)


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["check", "nothere.toml"], "no such model file"),
        (["check", "examples/case1.toml", "--ltl", "G F nowhere"], "does not declare"),
        (["check", "examples/case1.toml", "--ltl", "G F ("], "cannot parse"),
    ],
)
def test_check_bad_input(argv, needle):
    proc = subprocess.run(
        [sys.executable, "-m", "ltlrl", *argv],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={"PYTHONPATH": str(ROOT / "src")},
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and needle in proc.stderr


def test_check_malformed_model(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(
        json.dumps(
            {
                "format": "ltlrl-plmdp/1",
                "states": ["s0"],
                "actions": ["a"],
                "initial": "s0",
                "transitions": [["s0", "a", "s0", 0.7]],
                "labels": {},
            }
        )
    )
    proc = subprocess.run(
        [sys.executable, "-m", "ltlrl", "check", str(bad), "--ltl", "true"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={"PYTHONPATH": str(ROOT / "src")},
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "sum" in proc.stderr and "0.7" in proc.stderr


PAPER_PRISM = ROOT.parent / "shared" / "data" / "paper-models-prism" / "case2.prism"


@pytest.mark.skipif(not PAPER_PRISM.is_file(), reason="shared data absent")
def test_check_prism_model(capsys):
    pytest.importorskip("stormpy")
    code, out, err = run(
        capsys, "check", str(PAPER_PRISM), "--ltl", "G F B1 & G F B2 & G F B3 & G !obs", "--json"
    )
    assert code == 0, err
    data = json.loads(out)
    assert data["pmax"] == pytest.approx(1.0) and data["acceptance_sets"] == 3
    # Same answer as the TOML rendering of the same grid.
    code, out, _ = run(capsys, "check", str(ROOT / "examples" / "case2.toml"), "--json")
    assert json.loads(out)["product_states"] == data["product_states"]


@pytest.mark.parametrize("precision", ["1e-3", "1e-9"])
def test_check_reports_sound_bounds_of_the_asked_width(capsys, tmp_path, precision):
    """A random model whose Pmax is strictly between 0 and 1: the bounds contain the
    exact value (policy iteration) and are at most --precision apart (relative)."""
    import numpy as np

    from ltlrl.analysis import max_probability
    from ltlrl.models import plmdp_to_dict
    from tests.random_models import random_plmdp, random_task

    rng = np.random.default_rng(3)
    for _ in range(50):
        m = random_plmdp(rng, props=("a", "b"))
        f = random_task(rng, ("a", "b"))
        exact = max_probability(m, f, exact=True).pmax
        if 1e-3 < exact < 1 - 1e-3:
            break
    assert 1e-3 < exact < 1 - 1e-3
    path = tmp_path / "m.json"
    path.write_text(json.dumps(plmdp_to_dict(m)))
    code, out, err = run(
        capsys, "check", str(path), "--ltl", str(f), "--precision", precision, "--json"
    )
    assert code == 0, err
    data = json.loads(out)
    lo, hi = data["pmax_lower"], data["pmax_upper"]
    assert lo - 1e-12 <= exact <= hi + 1e-12
    assert hi - lo <= float(precision) * lo
    assert lo <= data["pmax"] <= hi


def test_check_rejects_a_precision_outside_0_1(capsys):
    code, _, err = run(capsys, "check", "case1", "--precision", "0")
    assert code == 2 and err.strip() == "ltlrl: error: need 0 < --precision < 1, not 0.0"
