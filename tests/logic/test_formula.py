"""Formula values: hash-consing, smart-constructor simplifications, printing, pickling."""

from __future__ import annotations

import copy
import os
import pickle
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ltlrl.logic import (
    And,
    Equiv,
    F,
    G,
    Implies,
    M,
    Not,
    Or,
    R,
    U,
    W,
    X,
    Xor,
    ap,
    evaluate_lasso,
    ff,
    parse,
    tt,
)
from ltlrl.logic import formula as fm
from tests.logic.reference import apply_op, successors
from tests.strategies import ALL_ATOMS, ATOMS, BINARY, NARY, UNARY, formulas, lassos

a, b, c = ap("a"), ap("b"), ap("c")
SRC = Path(__file__).resolve().parents[2] / "src"


# --- hash-consing -------------------------------------------------------------------


def test_structurally_equal_formulas_are_identical():
    assert ap("a") is a
    assert And(a, b) is And(b, a)
    assert Or(a, Or(b, c)) is Or(Or(c, b), a)
    assert U(a, b) is U(ap("a"), ap("b"))
    assert U(a, b) is not U(b, a)  # U is not commutative
    assert Implies(a, b) is not Implies(b, a)
    assert Equiv(a, b) is Equiv(b, a)
    assert Xor(a, b) is Xor(b, a)


def test_parse_is_hash_consed():
    assert parse("a & b") is parse("b & a")
    assert parse("a & b") is And(a, b)
    assert parse("G (a -> F b)") is G(Implies(a, F(b)))
    assert parse("(a | b) | c") is parse("c | (b | a)")


def test_equality_and_hash_are_identity():
    f = parse("a U (b & X c)")
    g = U(a, And(b, X(c)))
    assert f == g and hash(f) == hash(g)
    assert f != U(a, And(b, c))
    assert len({f, g, parse("a U (X c & b)")}) == 1
    assert {f: 1}[g] == 1


def test_immutability():
    f = parse("a U b")
    with pytest.raises(AttributeError):
        f.kind = "R"
    with pytest.raises(AttributeError):
        f.children = (b, a)
    with pytest.raises(AttributeError):
        a.name = "z"
    with pytest.raises(AttributeError):
        f.extra = 1  # __slots__: no new attributes
    with pytest.raises(AttributeError):
        del a.name
    assert f.kind == fm.UNTIL and f.children == (a, b) and a.name == "a"


def test_accessors_and_helpers():
    f = parse("(a U b) & X !c")
    assert f.kind == fm.AND
    u = parse("a U b")
    assert u.left is a and u.right is b
    assert X(c).operand is c
    assert f.atoms() == ("a", "b", "c")
    # distinct subformulas: a, b, c, !c, X !c, a U b, the conjunction
    assert f.size() == 7
    subs = list(f.subformulas())
    assert subs[-1] is f
    for i, g in enumerate(subs):  # children before parents
        assert all(subs.index(ch) < i for ch in g.children)
    assert (a & b) is And(a, b) and (a | b) is Or(a, b) and ~a is Not(a)
    assert repr(U(a, b)) == "parse('a U b')"


# --- pickling -----------------------------------------------------------------------


@settings(max_examples=100, deadline=None)
@given(formulas(ALL_ATOMS))
def test_pickle_and_copy_return_the_identical_object(f):
    assert pickle.loads(pickle.dumps(f)) is f
    assert copy.copy(f) is f
    assert copy.deepcopy(f) is f


def test_pickle_in_a_fresh_process_rebuilds_the_interned_value():
    f = parse('G (a -> F "x y") & (b U X c)')
    data = pickle.dumps([f, f.children[0], tt])
    code = (
        "import pickle, sys\n"
        "from ltlrl.logic import parse, tt\n"
        "fs = pickle.loads(sys.stdin.buffer.read())\n"
        "g = parse('G (a -> F \"x y\") & (b U X c)')\n"
        "assert fs[0] is g and fs[1] is g.children[0] and fs[2] is tt\n"
        "print(fs[0])\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        input=data,
        capture_output=True,
        check=True,
        env={**os.environ, "PYTHONPATH": str(SRC)},
    )
    assert out.stdout.decode().strip() == str(f)


# --- smart constructors -------------------------------------------------------------


@pytest.mark.parametrize(
    "built, expected",
    [
        (Not(Not(a)), a),
        (Not(tt), ff),
        (Not(ff), tt),
        (And(), tt),
        (Or(), ff),
        (And(a), a),
        (And(a, a), a),
        (And(a, tt), a),
        (And(a, ff), ff),
        (Or(a, tt), tt),
        (Or(a, ff), a),
        (And(a, Not(a)), ff),
        (Or(Not(b), b), tt),
        (Implies(tt, a), a),
        (Implies(ff, a), tt),
        (Implies(a, tt), tt),
        (Implies(a, a), tt),
        (Implies(a, ff), Not(a)),
        (Equiv(a, a), tt),
        (Equiv(a, tt), a),
        (Equiv(ff, a), Not(a)),
        (Xor(a, a), ff),
        (Xor(a, ff), a),
        (Xor(tt, a), Not(a)),
        (X(tt), tt),
        (X(ff), ff),
        (F(F(a)), F(a)),
        (G(G(a)), G(a)),
        (F(tt), tt),
        (G(ff), ff),
        (U(a, tt), tt),
        (U(a, ff), ff),
        (U(ff, b), b),
        (U(a, a), a),
        (U(tt, b), F(b)),
        (R(a, tt), tt),
        (R(a, ff), ff),
        (R(tt, b), b),
        (R(a, a), a),
        (R(ff, b), G(b)),
        (W(a, tt), tt),
        (W(tt, b), tt),
        (W(ff, b), b),
        (W(a, a), a),
        (W(a, ff), G(a)),
        (M(ff, b), ff),
        (M(a, ff), ff),
        (M(tt, b), b),
        (M(a, a), a),
        (M(a, tt), F(a)),
    ],
)
def test_trivial_simplifications(built, expected):
    assert built is expected


def test_nonsimplified_nodes_keep_their_operator():
    assert And(a, b).children == (a, b)
    assert Or(c, a, b).children == (a, b, c)  # canonical order
    assert And(a, And(b, c)).children == (a, b, c)  # flattened
    assert Xor(Xor(a, b), c).kind == fm.XOR and len(Xor(Xor(a, b), c).children) == 2
    assert G(F(a)).kind == fm.GLOBALLY and F(G(a)).kind == fm.FINALLY
    assert X(X(a)).operand is X(a)


@settings(max_examples=200, deadline=None)
@given(
    st.sampled_from(UNARY + BINARY + NARY),
    st.lists(formulas(ATOMS, 2), min_size=3, max_size=3),
    lassos(),
)
def test_constructor_simplifications_are_sound(op, operands, lasso):
    """The value of op(f, g, ...) is that of the operator applied to the operands' values."""
    prefix, cycle = lasso
    arity = 1 if op in UNARY else (2 if op in BINARY else len(operands))
    operands = operands[:arity]
    built = op(*operands)
    kind = {
        Not: fm.NOT,
        X: fm.NEXT,
        F: fm.FINALLY,
        G: fm.GLOBALLY,
        Implies: fm.IMPLIES,
        Equiv: fm.EQUIV,
        Xor: fm.XOR,
        U: fm.UNTIL,
        R: fm.RELEASE,
        W: fm.WEAK_UNTIL,
        M: fm.STRONG_RELEASE,
        And: fm.AND,
        Or: fm.OR,
    }[op]
    vals = [evaluate_lasso(g, prefix, cycle) for g in operands]
    n = len(prefix) + len(cycle)
    nxt = successors(len(prefix), n)
    expected = [apply_op(kind, vals, nxt, i) for i in range(n)]
    assert evaluate_lasso(built, prefix, cycle) == expected


def test_atom_names_are_validated():
    with pytest.raises(ValueError):
        ap("")
    with pytest.raises(ValueError):
        ap(3)  # type: ignore[arg-type]


# --- printing -----------------------------------------------------------------------


@pytest.mark.parametrize(
    "f, text",
    [
        (tt, "true"),
        (ff, "false"),
        (a, "a"),
        (ap("x y"), '"x y"'),
        (ap("G"), '"G"'),
        (ap("Fa"), '"Fa"'),
        (ap("F1"), "F1"),
        (ap("true"), '"true"'),
        (ap("U"), '"U"'),
        (ap("1"), '"1"'),
        (ap('q"\\'), r'"q\"\\"'),
        (Not(a), "!a"),
        (Not(And(a, b)), "!(a & b)"),
        (Not(X(a)), "!X a"),
        (G(F(a)), "G F a"),
        (X(ap("F1")), "X F1"),
        (F(U(a, b)), "F (a U b)"),
        (And(b, a), "a & b"),
        (Or(a, And(b, c)), "a | b & c"),
        (And(a, Or(b, c)), "a & (b | c)"),
        (U(a, U(b, c)), "a U b U c"),
        (U(U(a, b), c), "(a U b) U c"),
        (R(a, U(b, c)), "a R (b U c)"),
        (U(Not(a), b), "!a U b"),
        (U(F(a), b), "F a U b"),
        (Implies(a, Implies(b, c)), "a -> b -> c"),
        (Implies(Implies(a, b), c), "(a -> b) -> c"),
        (Equiv(a, Implies(b, c)), "a <-> (b -> c)"),
        (Xor(Xor(a, b), c), "a ^ b ^ c"),
        (Xor(a, Xor(b, c)), "a ^ (b ^ c)"),
        (Or(Xor(a, b), c), "a ^ b | c"),
        (Xor(And(a, b), c), "a & b ^ c"),
        (G(Implies(ap("req"), F(ap("grant")))), "G (req -> F grant)"),
    ],
)
def test_str_prints_spot_syntax(f, text):
    assert str(f) == text
    assert parse(text) is f


@settings(max_examples=400, deadline=None)
@given(formulas(ALL_ATOMS, 5))
def test_print_parse_round_trip(f):
    assert parse(str(f)) is f
    # Canonical values are fixed points of their own constructor.
    if f.children:
        assert fm.rebuild(f.kind, f.children) is f


@settings(max_examples=100, deadline=None)
@given(formulas(ALL_ATOMS, 4), formulas(ALL_ATOMS, 4))
def test_distinct_formulas_print_differently(f, g):
    assert (str(f) == str(g)) == (f is g)
