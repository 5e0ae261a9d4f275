"""What the documentation states is what the code and the committed results say (issue 17,
item 17): grid and JSON keys documented with their values (``docs/models.md``), every
shipped example listed by ``ltlrl examples``, the suite's numbers read from
``benchmarks/results/`` (``docs/benchmarks.md``, whose table ``benchmarks/tables.py``
makes)."""

from __future__ import annotations

import collections
import json
import re
import sys
from pathlib import Path

import pytest

from ltlrl.cli import main
from ltlrl.models import grid

ROOT = Path(__file__).resolve().parents[1]
MODELS = (ROOT / "docs" / "models.md").read_text()
BENCHMARKS = (ROOT / "docs" / "benchmarks.md").read_text()
RESULTS = ROOT / "benchmarks" / "results"


def test_start_corner_values_are_documented():
    for corner in grid._CORNERS:
        assert f'`"{corner}"`' in MODELS, corner
    assert '`"top-left"` (the default)' in MODELS


def test_initial_label_format_is_documented_and_as_documented(tmp_path):
    assert re.search(r"`initial_label` \(the first label, fixed: a list of propositions", MODELS)
    import ltlrl

    doc = json.loads((ROOT / "examples" / "example1.json").read_text())
    for fixed, mask in ((["r1"], 1 << doc.get("props", ["r1", "r2"]).index("r1")), ([], 0)):
        doc["initial_label"] = fixed
        path = tmp_path / "m.json"
        path.write_text(json.dumps(doc))
        model = ltlrl.load_model(path)
        assert model.initial_label == mask


def test_examples_lists_every_shipped_model_file(capsys):
    assert main(["examples"]) == 0
    out = capsys.readouterr().out
    shipped = [p for p in (ROOT / "examples").iterdir() if p.suffix in (".json", ".toml", ".prism")]
    assert shipped
    for p in shipped:
        assert (p.name if p.suffix == ".prism" else p.stem) in out, p.name
    walk = next(ln for ln in out.splitlines() if ln.startswith("walk.prism"))
    assert "--const" in walk and "ltlrl[prism]" in walk
    assert 'ltlrl check examples/walk.prism --ltl "G F goal & G !bad" --const N=4' in walk


def _suite(name: str) -> dict:
    return json.loads((RESULTS / f"suite_{name}.json").read_text())


def _row(recipe: str) -> list[str]:
    """The recipe's row of the suite table as the docs build renders it."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import tables

    assert "<!-- table: suite -->" in BENCHMARKS.splitlines()
    line = next(
        ln for ln in tables.render("suite").splitlines() if ln.startswith(f"| `{recipe}` |")
    )
    return [c.strip() for c in line.strip("|").split("|")]


@pytest.mark.parametrize(
    "recipe,file",
    [
        ("model-based", "model_based"),
        ("model-based-tight", "model_based_tight"),
        ("robust", "robust"),
        ("zeta-reach", "peers"),
        ("paper", "paper"),
        ("kc", "peers"),
    ],
)
def test_the_suite_table_is_the_committed_results(recipe, file):
    a = _suite(file)["summary"][recipe]["all"]
    row = _row(recipe)
    assert row[1:8] == [
        f"{a['runs']:,}",
        f"{100 * a['success_rate']:.1f}%",
        f"{a['steps_median']:,.0f}",
        f"{a['steps_p90']:,.0f}",
        f"{a['seconds_median']:.2f}",
        f"{a['seconds_p90']:.2f}",
        f"{100 * a['value_within']:.0f}%",
    ]


def test_the_suite_paragraph_counts_are_the_committed_results():
    runs = _suite("model_based")["runs"]
    failed = [r for r in runs if not r["success"]]
    models = collections.Counter(r["task"].split("/")[1] for r in failed)
    words = {1: "one", 2: "two", 3: "three", 4: "four", 5: "five"}
    assert (
        f"its {len(failed)} failures are on {words[len(models)]} Mungojerrie models" in BENCHMARKS
    )
    assert all(r["origin"] == "mungojerrie" for r in failed)
    others = [r for r in runs if r["origin"] != "mungojerrie"]
    assert all(r["success"] for r in others)
    assert f"({len(others)} of\n{len(others)} runs)" in BENCHMARKS or (
        f"({len(others)} of {len(others)} runs)" in " ".join(BENCHMARKS.split())
    )
    for m in models:
        assert f"`{m}`" in BENCHMARKS
    flat = " ".join(BENCHMARKS.split())
    ub = sum(r["upper_bound"] - r["pmax"] <= 0.01 for r in runs) / len(runs)
    assert f"within 0.01 of Pmax on {100 * ub:.0f} % of runs" in flat
    tight = _suite("model_based_tight")["runs"]
    lb = sum(r["lower_bound"] >= 0.95 * r["probability"] - 1e-12 for r in tight) / len(tight)
    assert f"LB ≥ 0.95·p on {100 * lb:.0f} % of runs" in flat
    low = sum(r["true_p_min"] < 0.01 for r in runs)
    assert f"also on the {low} runs whose model has a probability below" in flat
    missed = [r for r in runs if r.get("missed_support")]
    assert f"In {len(missed)} runs a choice" in flat
