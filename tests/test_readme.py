"""The README's Python snippets run as written (from a folder holding ``examples/``), and
two examples it used to hold, now on the docs pages (``docs/models.md``,
``docs/checking.md``), do what they say. Every docs page's snippets: ``test_docs.py``."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SNIPPETS = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)


def test_the_readme_has_snippets():
    assert len(SNIPPETS) >= 1
    assert any("ltlrl.learn(" in s for s in SNIPPETS)


@pytest.mark.parametrize("index", range(len(SNIPPETS)))
def test_snippet_runs_as_written(index, tmp_path, monkeypatch):
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    monkeypatch.chdir(tmp_path)
    code = compile(SNIPPETS[index], f"README.md python snippet {index + 1}", "exec")
    namespace: dict = {"__name__": "__readme__"}
    exec(code, namespace)  # noqa: S102 (the README's own code)
    assert "ltlrl" in namespace


def test_the_label_tables_example_loads(tmp_path):
    """The ``[[label]]`` example of the model formats page (documented before only in an
    error message)."""
    from ltlrl.models import load_model

    text = (ROOT / "docs" / "models.md").read_text()
    (block,) = re.findall(r"```toml\n(.*?)```", text, re.S)
    block = "\n".join(line.strip() for line in block.splitlines())
    path = tmp_path / "labels.toml"
    path.write_text('name = "labels"\nrows = 5\ncols = 5\nstart = [4, 0]\n' + block)
    model = load_model(path)
    g = model.grid

    def label(r, c):
        s = int(((g.cell_row == r) & (g.cell_col == c)).nonzero()[0][0])
        sets, probs = model.labels(s)
        return {frozenset(model.label_names(int(m))): float(p) for m, p in zip(sets, probs)}

    assert label(2, 3) == {frozenset({"Obs"}): pytest.approx(0.2), frozenset(): pytest.approx(0.8)}
    assert label(0, 4) == label(0, 0) == {frozenset({"Base1"}): 0.5, frozenset(): 0.5}


def test_the_prism_example_of_the_docs_runs_as_written():
    import json
    import subprocess
    import sys

    pytest.importorskip("stormpy")
    line = next(
        ln
        for ln in (ROOT / "docs" / "checking.md").read_text().splitlines()
        if ln.startswith("ltlrl check examples/walk.prism")
    )
    argv = line.split("#")[0].split()
    assert argv[:3] == ["ltlrl", "check", "examples/walk.prism"] and "--const N=4" in line
    formula = line.split('"')[1]
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "ltlrl",
            "check",
            argv[2],
            "--ltl",
            formula,
            "--const",
            "N=4",
            "--json",
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={"PYTHONPATH": str(ROOT / "src")},
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["pmax"] == 1.0
