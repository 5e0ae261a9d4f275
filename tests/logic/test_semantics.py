"""Exact lasso semantics: hand-checked values, fixpoint character, and random cross-checks."""

from __future__ import annotations

import pytest
from hypothesis import given, settings

from ltlrl.logic import Not, evaluate_lasso, holds_lasso, parse
from tests.logic.reference import naive_evaluate
from tests.strategies import formulas, lassos

A, B, AB, E = {"a"}, {"b"}, {"a", "b"}, set()


@pytest.mark.parametrize(
    "text, prefix, cycle, expected",
    [
        # G F / F G
        ("G F a", [], [A, E], True),
        ("G F a", [A], [E], False),
        ("G F a", [E, E, E], [E, E, A], True),
        ("F G a", [E], [A], True),
        ("F G a", [], [A, E], False),
        ("F G a", [A, A], [A, E], False),
        ("G a", [A], [A, A], True),
        ("G a", [A, A], [A, E], False),
        ("F a", [E, E, E], [E, A], True),
        # until family on the a-forever word
        ("a U b", [], [A], False),
        ("a W b", [], [A], True),
        ("a U b", [A, A], [B], True),
        ("a U b", [A, E], [B], False),
        ("a U b", [], [B], True),
        ("a W b", [A, E], [B], False),
        ("a W b", [A, A], [E, B], False),
        # release family
        ("a R b", [], [B], True),
        ("a R b", [B], [E], False),
        ("a R b", [B, AB], [E], True),
        ("a R b", [B, A], [E], False),
        ("a R b", [AB], [E], True),
        ("a M b", [], [B], False),
        ("a M b", [B], [AB], True),
        ("a M b", [B, A], [AB], False),
        ("a M b", [AB], [E], True),
        # next: the successor of the last position is the loop start
        ("X a", [E], [A], True),
        ("X a", [A], [E], False),
        ("X a", [], [A, E], False),
        ("X X a", [], [A, E], True),  # a, {}, a, ... : position 2 is the loop start again
        ("X X a", [], [A, E, E], False),
        ("X X X a", [], [A, E, E], True),
        ("X X a", [E], [E, A], True),
        ("X X a", [E], [A, E], False),
        ("X X X a", [E], [A, E], True),
        # Boolean connectives
        ("a -> b", [A], [E], False),
        ("a -> b", [E], [E], True),
        ("a <-> b", [AB], [E], True),
        ("a <-> b", [A], [E], False),
        ("a ^ b", [A], [E], True),
        ("a ^ b", [AB], [E], False),
        ("true", [], [E], True),
        ("false", [], [A], False),
        # nested: request/response
        ("G (a -> F b)", [A, E], [B, A, E], True),
        ("G (a -> F b)", [B], [A, E], False),
        ("G (a -> X b)", [A, B], [E], True),
        ("G (a -> X b)", [A, E], [E], False),
    ],
)
def test_hand_checked_values(text, prefix, cycle, expected):
    assert holds_lasso(parse(text), prefix, cycle) is expected


def test_next_wraps_to_the_loop_start_not_to_position_zero():
    # Positions: 0 = {a} (prefix), 1 = {} (cycle, successor of itself).
    assert evaluate_lasso(parse("X a"), [A], [E]) == [False, False]
    # Positions: 0 = {a}, 1 = {} ; the successor of 1 is 0.
    assert evaluate_lasso(parse("X a"), [], [A, E]) == [False, True]
    # Positions 0 = {}, 1 = {a}, 2 = {} ; successors 0->1, 1->2, 2->1.
    assert evaluate_lasso(parse("X a"), [E], [A, E]) == [True, False, True]
    assert evaluate_lasso(parse("X X a"), [E], [A, E]) == [False, True, False]


def test_until_family_are_least_fixpoints():
    # On a loop where the eventuality never happens, x = b | (a & X x) and x = X x are
    # satisfied by "all true" as well; the least solution (false) is the right one.
    assert evaluate_lasso(parse("F a"), [], [E, E]) == [False, False]
    assert evaluate_lasso(parse("F a"), [B], [E, B, E]) == [False] * 4
    assert evaluate_lasso(parse("a U b"), [A], [A, A]) == [False] * 3
    assert evaluate_lasso(parse("b M a"), [A], [A, A]) == [False] * 3
    assert evaluate_lasso(parse("G F a"), [A], [E, E]) == [False] * 3


def test_release_family_are_greatest_fixpoints():
    # The dual: all-false would solve x = a & X x too; the greatest solution holds.
    assert evaluate_lasso(parse("G a"), [], [A, A]) == [True, True]
    assert evaluate_lasso(parse("a W b"), [A], [A, A]) == [True] * 3
    assert evaluate_lasso(parse("b R a"), [A], [A, A]) == [True] * 3
    assert evaluate_lasso(parse("F G a"), [E], [A, A]) == [True] * 3


def test_values_at_every_position():
    f = parse("a U b")
    # 0:{a} 1:{} 2:{a} 3:{b} ; loop back to 2
    assert evaluate_lasso(f, [A, E], [A, B]) == [False, False, True, True]
    assert evaluate_lasso(parse("F b"), [A, E], [A, B]) == [True] * 4
    assert evaluate_lasso(parse("G a"), [A, E], [A, A]) == [False, False, True, True]


def test_letters_may_be_any_iterable_of_names():
    f = parse('G F "x y" & F b')
    assert holds_lasso(f, [["b"]], [("x y",), []])
    assert not holds_lasso(f, [frozenset()], [["x y"]])


def test_empty_cycle_is_rejected():
    with pytest.raises(ValueError):
        holds_lasso(parse("a"), [A], [])


@settings(max_examples=200, deadline=None)
@given(formulas(), lassos())
def test_agrees_with_naive_definitions_at_every_position(f, lasso):
    prefix, cycle = lasso
    assert evaluate_lasso(f, prefix, cycle) == naive_evaluate(f, prefix, cycle)


@settings(max_examples=150, deadline=None)
@given(formulas(), lassos())
def test_negation_flips_the_value(f, lasso):
    prefix, cycle = lasso
    assert holds_lasso(f, prefix, cycle) != holds_lasso(Not(f), prefix, cycle)


@settings(max_examples=150, deadline=None)
@given(formulas(), lassos())
def test_value_depends_only_on_the_infinite_word(f, lasso):
    """Different lasso presentations of the same word give the same value."""
    prefix, cycle = lasso
    value = holds_lasso(f, prefix, cycle)
    assert holds_lasso(f, prefix + cycle, cycle) == value  # unroll once
    assert holds_lasso(f, prefix, cycle + cycle) == value  # double the loop
    rotated = cycle[1:] + cycle[:1]
    assert holds_lasso(f, prefix + cycle[:1], rotated) == value  # shift the loop start
