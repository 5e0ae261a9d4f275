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
    code, out, err = run(capsys, "translate", "G F Base1 & G F Base2 & G F Base3 & G !Obs",
                         "--json")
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


@pytest.mark.parametrize("argv,needle", [
    (["translate", "G F a &"], "found end of input at position 8"),
    (["translate", "a $ b"], "unexpected character"),
    (["translate", "(a"], "expected ')'"),
    (["translate", "missing.ltl"], "no such formula file"),
    (["translate", "a", "--format", "png"], "invalid choice"),
    (["translate", " & ".join(f"G F p{i}" for i in range(20))], "at most 16"),
])
def test_bad_input_exits_2_with_one_line(argv, needle):
    proc = subprocess.run([sys.executable, "-m", "ltlrl", *argv], capture_output=True,
                          text=True, cwd=ROOT, env={"PYTHONPATH": str(ROOT / "src")})
    assert proc.returncode == 2
    assert proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert needle in lines[0]
