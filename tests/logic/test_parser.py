"""The Spot/Owl-syntax parser: precedence, atoms, glyphs, constants and syntax errors."""

from __future__ import annotations

import pytest

from ltlrl.logic import (
    And,
    Equiv,
    F,
    Formula,
    G,
    Implies,
    LTLSyntaxError,
    M,
    Not,
    Or,
    R,
    U,
    W,
    X,
    Xor,
    ap,
    ff,
    parse,
    tt,
)

a, b, c, d = ap("a"), ap("b"), ap("c"), ap("d")


@pytest.mark.parametrize(
    "text, bracketed, expected",
    [
        ("a | b & c", "a | (b & c)", Or(a, And(b, c))),
        ("a & b | c", "(a & b) | c", Or(And(a, b), c)),
        ("a -> b -> c", "a -> (b -> c)", Implies(a, Implies(b, c))),
        ("a U b U c", "a U (b U c)", U(a, U(b, c))),
        ("a U b R c", "a U (b R c)", U(a, R(b, c))),
        ("a W b M c", "a W (b M c)", W(a, M(b, c))),
        ("!a U b", "(!a) U b", U(Not(a), b)),
        ("F a U b", "(F a) U b", U(F(a), b)),
        ("X a R G b", "(X a) R (G b)", R(X(a), G(b))),
        ("a & b U c", "a & (b U c)", And(a, U(b, c))),
        ("a U b & c", "(a U b) & c", And(U(a, b), c)),
        ("a ^ b | c", "(a ^ b) | c", Or(Xor(a, b), c)),
        ("a | b ^ c", "a | (b ^ c)", Or(a, Xor(b, c))),
        ("a ^ b & c", "a ^ (b & c)", Xor(a, And(b, c))),
        ("a ^ b ^ c", "(a ^ b) ^ c", Xor(Xor(a, b), c)),
        ("a <-> b -> c", "a <-> (b -> c)", Equiv(a, Implies(b, c))),
        ("a -> b <-> c", "a -> (b <-> c)", Implies(a, Equiv(b, c))),
        ("a <-> b <-> c", "a <-> (b <-> c)", Equiv(a, Equiv(b, c))),
        ("a | b -> c & d", "(a | b) -> (c & d)", Implies(Or(a, b), And(c, d))),
        ("!a & b", "(!a) & b", And(Not(a), b)),
        ("!(a & b)", "!(a & b)", Not(And(a, b))),
        ("X X a", "X (X a)", X(X(a))),
        ("G a -> F b", "(G a) -> (F b)", Implies(G(a), F(b))),
        ("((a))", "a", a),
    ],
)
def test_precedence(text, bracketed, expected):
    assert parse(text) is expected
    assert parse(bracketed) is expected


@pytest.mark.parametrize(
    "text, expected",
    [
        ("GFa", G(F(a))),
        ("G(F(a))", G(F(a))),
        ("FGa", F(G(a))),
        ("XXa", X(X(a))),
        ("GFBase1", G(F(ap("Base1")))),
        ("!GFa", Not(G(F(a)))),
        ("Base1", ap("Base1")),
        ("S2", ap("S2")),
        ("_x", ap("_x")),
        ("a_b2", ap("a_b2")),
        ('"x y"', ap("x y")),
        ('"G"', ap("G")),
        ('"a\\"b"', ap('a"b')),
        ("X1", ap("X1")),
        ("F0x", ap("F0x")),
        ("G2", ap("G2")),
        ("X X1", X(ap("X1"))),
        ("GX1", G(ap("X1"))),
        ("true1", ap("true1")),
        ("Ua", ap("Ua")),
        ("aUb", ap("aUb")),
        ("a U b", U(a, b)),
    ],
)
def test_atoms_and_fused_prefix_operators(text, expected):
    assert parse(text) is expected


@pytest.mark.parametrize(
    "glyphs, ascii_form",
    [
        ("□◇ a", "G F a"),
        ("◯a", "X a"),
        ("○a", "X a"),
        ("⋄a", "F a"),
        ("¬a ∧ b", "!a & b"),
        ("a ∨ b", "a | b"),
        ("a → b", "a -> b"),
        ("a ↔ b", "a <-> b"),
        ("a ⊕ b", "a ^ b"),
        ("[]<> a", "G F a"),
        ("<> a", "F a"),
        ("[] (a → ◇ b)", "G (a -> F b)"),
        ("a => b", "a -> b"),
        ("a <=> b", "a <-> b"),
        ("a && b || c", "a & b | c"),
        ("a /\\ b \\/ c", "a & b | c"),
        ("~a", "!a"),
        ("a xor b", "a ^ b"),
        ("a V b", "a R b"),
        ("⊤ ∧ a", "true & a"),
        ("a ∨ ⊥", "a | false"),
    ],
)
def test_glyphs_and_alternative_spellings(glyphs, ascii_form):
    assert parse(glyphs) is parse(ascii_form)


def test_constants():
    assert parse("true") is tt and parse("1") is tt
    assert parse("false") is ff and parse("0") is ff
    assert parse("a & 1") is a
    assert parse("a | 0") is a
    assert parse("a U 0") is ff
    assert parse("1 U a") is F(a)
    assert parse("!0") is tt
    assert parse("(true)") is tt


def test_formula_argument_is_returned_unchanged():
    f = U(a, b)
    assert parse(f) is f
    with pytest.raises(TypeError):
        parse(3)  # type: ignore[arg-type]


def test_whitespace_is_insignificant():
    assert parse("  a\tU\n( b&c )  ") is U(a, And(b, c))


@pytest.mark.parametrize(
    "text, position, message",
    [
        (
            "a &",
            3,
            "expected an atom, a constant, '(' or a prefix operator (! X F G), found end of input",
        ),
        ("(a", 2, "expected ')' or a binary operator, found end of input"),
        ("a b", 2, "expected a binary operator or end of input, found 'b'"),
        (")", 0, "expected an atom, a constant, '(' or a prefix operator (! X F G), found ')'"),
        (
            "a $ b",
            2,
            "unexpected character '$': expected an atom, a constant, an operator or a parenthesis",
        ),
        ("", 0, "expected a formula, found end of input"),
        ("   ", 0, "expected a formula, found end of input"),
        ('"unterminated', 0, "unterminated quoted atom: expected a closing '\"'"),
        ('a & ""', 4, "empty quoted atom: expected a non-empty name"),
        (
            "X",
            1,
            "expected an atom, a constant, '(' or a prefix operator (! X F G), found end of input",
        ),
        (
            "a U U b",
            4,
            "expected an atom, a constant, '(' or a prefix operator (! X F G), found 'U'",
        ),
        ("(a))", 3, "expected a binary operator or end of input, found ')'"),
        ("(a b)", 3, "expected ')' or a binary operator, found 'b'"),
        (
            "a & ()",
            5,
            "expected an atom, a constant, '(' or a prefix operator (! X F G), found ')'",
        ),
    ],
)
def test_syntax_errors(text, position, message):
    with pytest.raises(LTLSyntaxError) as info:
        parse(text)
    err = info.value
    assert isinstance(err, ValueError)
    assert err.position == position
    assert err.message == message
    assert err.text == text
    assert "expected" in message.replace("unexpected", "")
    assert str(err).startswith(f"{message} at position {position + 1}: ")


def test_error_text_marks_the_position():
    with pytest.raises(LTLSyntaxError) as info:
        parse("a b")
    assert str(info.value).endswith("a \u2192b")
    with pytest.raises(LTLSyntaxError) as info:
        parse("")
    assert str(info.value).endswith("(empty formula)")


def test_result_types():
    assert isinstance(parse("G (a -> F b)"), Formula)
