"""Owl's size suite (``../shared/data/owl-ldgba-sizes.json``): language and size checks."""

from __future__ import annotations

import json
import random
from pathlib import Path

import pytest

from ltlrl.automata.translation import translate
from ltlrl.logic import holds_lasso, parse

DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "owl-ldgba-sizes.json"


def _entries(max_atoms: int):
    if not DATA.is_file():
        return []
    out = []
    for e in json.loads(DATA.read_text())["formulas"]:
        f = parse(e["formula"])
        if len(f.atoms()) <= max_atoms:
            out.append((e["formula"], e["owl_symmetric_states"]))
    return out


SMALL = _entries(3)
SAMPLE = _entries(5)[::4]


@pytest.mark.skipif(not SMALL, reason=f"{DATA} is absent")
def test_sizes_against_owl_on_formulas_with_at_most_three_atoms():
    ours = owl = 0
    for text, owl_states in SMALL:
        ours += translate(text).stats()["eps_free_states"]
        owl += owl_states
    # Measured: see benchmarks/translator_sizes.py for the whole suite.
    assert len(SMALL) > 300
    assert ours <= 1.15 * owl, (ours, owl)


@pytest.mark.skipif(not SAMPLE, reason=f"{DATA} is absent")
def test_owl_suite_sample_matches_semantics():
    rng = random.Random(5)
    for text, _ in SAMPLE:
        phi = parse(text)
        aut = translate(phi)
        atoms = phi.atoms()
        for _ in range(12):
            prefix = [{a for a in atoms if rng.random() < 0.5} for _ in range(rng.randint(0, 3))]
            cycle = [{a for a in atoms if rng.random() < 0.5} for _ in range(rng.randint(1, 3))]
            assert aut.accepts_lasso(prefix, cycle) == holds_lasso(phi, prefix, cycle), text
