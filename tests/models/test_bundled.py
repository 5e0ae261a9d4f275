"""The bundled examples ship inside the package and load by name from anywhere."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import ltlrl
from ltlrl.models import ModelError, bundled

ROOT = Path(__file__).resolve().parents[2]
NAMES = ["case1", "case2", "case3", "example1", "office"]


def test_the_bundled_models_are_the_repositorys_examples():
    assert bundled.names() == NAMES
    for name in NAMES:
        path = bundled.model_path(name)
        repo = ROOT / "examples" / path.name
        assert path.read_bytes() == repo.read_bytes()
        assert bundled.path(name + ".ltl").is_file()
    assert bundled.model_path("nothing") is None


def test_load_model_takes_a_bundled_name_from_any_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    model = ltlrl.load_model("case1")
    assert model.name == "case1" and model.num_states == 20 and model.task == "F G t & G !u"
    with pytest.raises(
        ModelError,
        match=r"no such model file: nope \(bundled examples: "
        r"case1, case2, case3, example1, office\)",
    ):
        ltlrl.load_model("nope")


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """The package copied as an installation would hold it (the examples folder a real
    folder, nothing of the checkout around it), and an empty working directory."""
    base = tmp_path_factory.mktemp("site")
    shutil.copytree(
        ROOT / "src" / "ltlrl",
        base / "site" / "ltlrl",
        ignore=shutil.ignore_patterns("__pycache__"),
    )
    (base / "empty").mkdir()
    return base


def run_installed(installed, *argv):
    return subprocess.run(
        [sys.executable, "-m", "ltlrl", *argv],
        capture_output=True,
        text=True,
        cwd=installed / "empty",
        env={"PYTHONPATH": str(installed / "site")},
        timeout=600,
    )


def test_every_verb_takes_a_bundled_example_outside_a_checkout(installed):
    proc = run_installed(installed, "examples", "--json")
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(proc.stdout)
    assert [r["name"] for r in rows] == NAMES
    assert all(Path(r["file"]).is_file() for r in rows)
    proc = run_installed(installed, "check", "case1", "--json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["pmax"] == pytest.approx(1.0)
    proc = run_installed(
        installed,
        "learn",
        "example1",
        "--recipe",
        "paper",
        "--episodes",
        "50",
        "--out",
        "run",
        "--quiet",
        "--json",
    )
    assert proc.returncode == 0, proc.stderr
    proc = run_installed(installed, "check", "example1", "--policy", "run", "--json")
    assert proc.returncode == 0, proc.stderr
    assert "policy_probability" in json.loads(proc.stdout)


def test_reproduce_works_outside_a_checkout(installed):
    """Before, reproduce looked for its models three folders above its own file."""
    proc = run_installed(installed, "reproduce", "example1", "--out", "paper", "--episodes", "50")
    assert proc.returncode == 0, proc.stderr
    report = (installed / "empty" / "paper" / "report.md").read_text()
    assert "Example 1" in report
