"""Degeneralisation keeps the language and the limit-deterministic shape."""

from __future__ import annotations

import random

import pytest

from ltlrl.automata.degeneralize import degeneralize
from ltlrl.automata.translation import translate
from ltlrl.logic import holds_lasso, parse

FORMULAS = [
    "G F a & G F b & G F c & G !(a & b)",
    "G F a & G F b",
    "G(a -> F b) & G F c",
    "(GFa & FGb) | (FG!a & GF!b)",
    "G F Base1 & G F Base2 & G F Base3 & G !Obs & G(Sply -> X(!Sply U (Base1 | Base2 | Base3)))",
    "FG a & G !b",
]


@pytest.mark.parametrize("text", FORMULAS)
def test_same_language_one_set(text):
    phi = parse(text)
    aut = translate(phi)
    ldba = degeneralize(aut)
    assert ldba.acceptance_sets == 1
    assert ldba.is_limit_deterministic()
    assert ldba.jump_count >= aut.jump_count
    rng = random.Random(3)
    atoms = phi.atoms()
    for _ in range(300):
        prefix = [{x for x in atoms if rng.random() < 0.4} for _ in range(rng.randint(0, 3))]
        cycle = [{x for x in atoms if rng.random() < 0.4} for _ in range(rng.randint(1, 5))]
        expected = holds_lasso(phi, prefix, cycle)
        assert ldba.accepts_lasso(prefix, cycle) == expected, (text, prefix, cycle)


def test_counter_sizes():
    # GF a & GF b & GF c: 1 state with 3 sets → 3 counter states with 1 set.
    ldba = degeneralize(translate("G F a & G F b & G F c"))
    assert ldba.num_states == 3
    # One letter carrying all marks completes a round in one step.
    q, marks = ldba.successor(ldba.initial, ldba.letter({"a", "b", "c"}))
    assert q == ldba.initial and marks == frozenset({0})
    q, marks = ldba.successor(ldba.initial, ldba.letter({"a"}))
    assert q != ldba.initial and not marks


def test_single_set_is_unchanged():
    aut = translate("F G a")
    assert degeneralize(aut) is aut
