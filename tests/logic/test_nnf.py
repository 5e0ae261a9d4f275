"""Negation normal form and the syntactic safety / co-safety fragments."""

from __future__ import annotations

import pytest
from hypothesis import given, settings

from ltlrl.logic import (
    And,
    F,
    G,
    M,
    Not,
    Or,
    R,
    U,
    W,
    X,
    ap,
    ff,
    holds_lasso,
    is_cosafety,
    is_safety,
    nnf,
    parse,
    tt,
)
from ltlrl.logic import formula as fm
from ltlrl.logic.nnf import is_nnf, is_propositional
from tests.strategies import formulas, lassos

a, b, c = ap("a"), ap("b"), ap("c")


def in_nnf(f) -> bool:
    """Negations only directly on atoms, and no ->, <->, ^ anywhere (checked by hand)."""
    if f.kind in (fm.IMPLIES, fm.EQUIV, fm.XOR):
        return False
    if f.kind == fm.NOT:
        return f.operand.kind == fm.AP
    return all(in_nnf(g) for g in f.children)


@pytest.mark.parametrize(
    "text, expected",
    [
        ("!(a & b)", Or(Not(a), Not(b))),
        ("!(a | !b)", And(Not(a), b)),
        ("!X a", X(Not(a))),
        ("!F a", G(Not(a))),
        ("!G a", F(Not(a))),
        ("!(a U b)", R(Not(a), Not(b))),
        ("!(a R b)", U(Not(a), Not(b))),
        ("!(a W b)", M(Not(a), Not(b))),
        ("!(a M b)", W(Not(a), Not(b))),
        ("a -> b", Or(Not(a), b)),
        ("!(a -> b)", And(a, Not(b))),
        ("a <-> b", Or(And(a, b), And(Not(a), Not(b)))),
        ("!(a <-> b)", And(Or(Not(a), Not(b)), Or(a, b))),
        ("a ^ b", Or(And(a, Not(b)), And(Not(a), b))),
        ("!G(a -> F b)", F(And(a, G(Not(b))))),
        ("!!a", a),
        ("!true", ff),
        ("!false", tt),
        ("G F a", G(F(a))),
    ],
)
def test_nnf_examples(text, expected):
    assert nnf(parse(text)) is expected


@settings(max_examples=200, deadline=None)
@given(formulas(), lassos())
def test_nnf_preserves_semantics(f, lasso):
    prefix, cycle = lasso
    value = holds_lasso(f, prefix, cycle)
    assert holds_lasso(nnf(f), prefix, cycle) == value
    assert holds_lasso(nnf(Not(f)), prefix, cycle) == (not value)
    assert holds_lasso(nnf(f, negate=True), prefix, cycle) == (not value)


@settings(max_examples=200, deadline=None)
@given(formulas())
def test_nnf_shape(f):
    g, h = nnf(f), nnf(Not(f))
    assert in_nnf(g) and in_nnf(h)
    assert is_nnf(g) and is_nnf(h)
    assert is_nnf(f) == in_nnf(f)
    assert nnf(f, negate=True) is h
    assert nnf(g) is g  # idempotent
    assert set(g.atoms()) <= set(f.atoms())
    # NNF only pushes negations down: no new temporal operators beyond duals.
    temporal = {
        fm.NEXT,
        fm.FINALLY,
        fm.GLOBALLY,
        fm.UNTIL,
        fm.RELEASE,
        fm.WEAK_UNTIL,
        fm.STRONG_RELEASE,
    }
    if not any(s.kind in temporal for s in f.subformulas()):
        assert not any(s.kind in temporal for s in g.subformulas())


@settings(max_examples=150, deadline=None)
@given(formulas())
def test_safety_and_cosafety_are_dual(f):
    assert is_safety(nnf(f)) == is_cosafety(nnf(Not(f)))
    assert is_cosafety(nnf(f)) == is_safety(nnf(Not(f)))


@pytest.mark.parametrize(
    "text, safety, cosafety",
    [
        ("a", True, True),
        ("!a & (b | c)", True, True),
        ("X X a", True, True),
        ("G a", True, False),
        ("a W b", True, False),
        ("a R b", True, False),
        ("F a", False, True),
        ("a U b", False, True),
        ("a M b", False, True),
        ("G F a", False, False),
        ("F a & G b", False, False),
        ("G (a -> X b)", True, False),
        ("a U (b & X c)", False, True),
    ],
)
def test_fragments(text, safety, cosafety):
    f = nnf(parse(text))
    assert is_safety(f) is safety
    assert is_cosafety(f) is cosafety


def test_is_nnf_and_is_propositional():
    assert is_nnf(parse("!a U (b & X !c)"))
    assert not is_nnf(parse("!(a U b)"))
    assert not is_nnf(parse("a -> b"))
    assert not is_nnf(parse("a ^ b"))
    assert is_propositional(parse("!a & (b -> c)"))
    assert is_propositional(parse("(a <-> b) ^ c"))
    assert is_propositional(parse("true"))
    assert not is_propositional(parse("a & X b"))
    assert not is_propositional(parse("F a"))
