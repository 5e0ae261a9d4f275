"""The translator against exact LTL semantics on lasso words, and its sizes."""

from __future__ import annotations

import itertools
import random

import pytest

from ltlrl.automata.ldgba import LDGBA
from ltlrl.automata.translation import TranslationLimitError, translate
from ltlrl.logic import formula as fm
from ltlrl.logic import holds_lasso, parse
from ltlrl.logic.formula import Formula

ATOMS = ("a", "b", "c")
OPERATORS = ("!", "&", "|", "->", "<->", "^", "X", "F", "G", "U", "R", "W", "M")

PAPER_TASKS = {
    "example1": ("G F r1 & G F r2", 2),
    "case1": ("F G t & G !u", 1),
    "case2": ("G F Base1 & G F Base2 & G F Base3 & G !Obs", 3),
    "case3": (
        "G F Base1 & G F Base2 & G F Base3 & G !Obs"
        " & G(Sply -> X(!Sply U (Base1 | Base2 | Base3)))",
        3,
    ),
    "office": ("G F S2 & G F S3 & G F S5 & G F S9 & G F S0 & G !Obs", 5),
}

TRICKY = [
    "FG(a U b)",
    "GF(a & Xb)",
    "G(a -> X(!a U b))",
    "XXa & GFb",
    "GFGa",
    "FGFa",
    "!(a U (b W c))",
    "(GFa & FGb) | (FG!a & GF!b)",
    "F a & FG b",
    "F a & (FG b | GF a)",
    "G(a | F b) & G(b | F a)",
    "a R (b M c)",
    "(a W b) U (b R a)",
    "X(a U b) <-> G F a",
    "G(a -> F(b & X !b))",
    "F(a & X G !a) | G F a",
]


def random_formula(rng: random.Random, depth: int) -> Formula:
    if depth == 0 or rng.random() < 0.2:
        r = rng.random()
        if r < 0.04:
            return fm.tt
        if r < 0.08:
            return fm.ff
        return fm.ap(rng.choice(ATOMS))
    op = rng.choice(OPERATORS)
    if op in ("!", "X", "F", "G"):
        return fm.CONSTRUCTORS[op](random_formula(rng, depth - 1))
    return fm.CONSTRUCTORS[op](random_formula(rng, depth - 1), random_formula(rng, depth - 1))


def random_lasso(rng: random.Random, atoms, max_prefix=4, max_cycle=4):
    def letter():
        return {a for a in atoms if rng.random() < 0.5}

    return (
        [letter() for _ in range(rng.randint(0, max_prefix))],
        [letter() for _ in range(rng.randint(1, max_cycle))],
    )


def all_lassos(atoms, max_len):
    letters = [set(c) for r in range(len(atoms) + 1) for c in itertools.combinations(atoms, r)]
    for total in range(1, max_len + 1):
        for word in itertools.product(letters, repeat=total):
            for split in range(total):
                yield list(word[:split]), list(word[split:])


def assert_limit_deterministic_shape(aut: LDGBA) -> None:
    """Jumps only Q_I → Q_D, Q_D closed and deterministic, marks only in Q_D."""
    qi = aut.initial_component
    for q in aut.states:
        assert aut.is_deterministic_state(q)
        if q in qi:
            assert all(not e.marks for e in aut.edges[q])
            assert all(t not in qi for t in aut.jumps(q))
        else:
            assert not aut.jumps(q)
            assert all(e.target not in qi for e in aut.edges[q])
    assert aut.is_limit_deterministic()


@pytest.mark.parametrize("seed", range(6))
def test_random_formulas_match_semantics(seed):
    """50 formulas per seed (300 in all), depth ≤ 4, 30 lassos each, φ and ¬φ."""
    rng = random.Random(1000 + seed)
    for _ in range(50):
        phi = random_formula(rng, 4)
        aut, neg = translate(phi), translate(fm.Not(phi))
        assert_limit_deterministic_shape(aut)
        for _ in range(30):
            prefix, cycle = random_lasso(rng, ATOMS)
            expected = holds_lasso(phi, prefix, cycle)
            assert aut.accepts_lasso(prefix, cycle) == expected, (str(phi), prefix, cycle)
            assert neg.accepts_lasso(prefix, cycle) != expected, (str(phi), prefix, cycle)


@pytest.mark.parametrize("seed", range(2))
def test_random_formulas_without_selector(seed):
    """The plain construction (every fixpoint guessed) is exact too."""
    rng = random.Random(2000 + seed)
    for _ in range(40):
        phi = random_formula(rng, 3)
        aut = translate(phi, selector=False)
        for _ in range(20):
            prefix, cycle = random_lasso(rng, ATOMS)
            assert aut.accepts_lasso(prefix, cycle) == holds_lasso(phi, prefix, cycle), str(phi)


@pytest.mark.parametrize("text", TRICKY)
def test_tricky_formulas_on_all_short_lassos(text):
    """Every lasso of length ≤ 4 over the formula's atoms (2 or 3 of them)."""
    phi = parse(text)
    atoms = phi.atoms()
    max_len = 4 if len(atoms) <= 2 else 3
    aut, neg = translate(phi), translate(fm.Not(phi))
    n = 0
    for prefix, cycle in all_lassos(atoms, max_len):
        expected = holds_lasso(phi, prefix, cycle)
        assert aut.accepts_lasso(prefix, cycle) == expected, (text, prefix, cycle)
        assert neg.accepts_lasso(prefix, cycle) != expected, (text, prefix, cycle)
        n += 1
    letters = 2 ** len(atoms)
    assert n == sum(total * letters**total for total in range(1, max_len + 1))


@pytest.mark.parametrize("name", PAPER_TASKS)
def test_paper_tasks(name):
    text, sets = PAPER_TASKS[name]
    phi = parse(text)
    aut = translate(phi)
    assert aut.acceptance_sets == sets  # one accepting set per GF obligation
    assert_limit_deterministic_shape(aut)
    rng = random.Random(7)
    for _ in range(300):
        prefix, cycle = random_lasso(rng, phi.atoms(), 3, 5)
        assert aut.accepts_lasso(prefix, cycle) == holds_lasso(phi, prefix, cycle)


def test_paper_tasks_accept_the_intended_behaviour():
    case2 = translate(PAPER_TASKS["case2"][0])
    assert case2.accepts_lasso([], [{"Base1"}, {"Base2"}, {"Base3"}])
    assert not case2.accepts_lasso([], [{"Base1"}, {"Base2"}])
    assert not case2.accepts_lasso([{"Obs"}], [{"Base1"}, {"Base2"}, {"Base3"}])
    case3 = translate(PAPER_TASKS["case3"][0])
    assert case3.accepts_lasso([], [{"Sply"}, {"Base1"}, {"Base2"}, {"Base3"}])
    # A second supply before any base violates the supply rule.
    assert not case3.accepts_lasso([], [{"Sply"}, {"Sply"}, {"Base1"}, {"Base2"}, {"Base3"}])
    assert case3.accepts_lasso([], [{"Sply"}, {"Sply", "Base1"}, {"Base2"}, {"Base3"}])


# Worked examples of ldgba-translation.md §3: (formula, states with jumps, jumps,
# ε-free states, sets). GF a ∧ GF b and the case-2 shape are smaller here (1 state)
# thanks to the deterministic shortcut.
WORKED = [
    ("GF a & GF b", 1, 0, 1, 2),
    ("FG a & G !u", 2, 1, 2, 1),
    ("(GF b1 & GF b2 & GF b3) & G !o", 1, 0, 1, 3),
    ("G(s -> X(!s U (b1 | b2 | b3))) & GF b1 & GF b2 & GF b3 & G !o", 6, 4, 5, 3),
    ("a U b", 2, 0, 2, 1),
    ("G(a -> F b)", 5, 4, 4, 1),
    ("FG(a U b)", 2, 1, 2, 1),
]


@pytest.mark.parametrize("text,states,jumps,eps_free,sets", WORKED)
def test_worked_example_sizes(text, states, jumps, eps_free, sets):
    s = translate(text).stats()
    assert (s["states"], s["jumps"], s["eps_free_states"], s["acceptance_sets"]) == (
        states,
        jumps,
        eps_free,
        sets,
    )


def test_g_a_implies_f_b_structure():
    aut = translate("G(a -> F b)")
    assert aut.stats()["initial_states"] == 2
    q0 = aut.initial
    a, b = aut.letter({"a"}), aut.letter({"b"})
    q1, marks = aut.successor(q0, a)
    assert q1 != q0 and not marks
    assert aut.successor(q1, b)[0] == q0
    assert len(aut.jumps(q0)) == 2


def test_safety_and_gf_formulas_are_deterministic():
    for text in ["G F a", "G !o & G F a & G F b", "G(a -> X b) & G F c", "G a", "true"]:
        aut = translate(text)
        assert aut.jump_count == 0 and not aut.initial_component, text


def test_constants():
    assert translate("false").stats()["eps_free_states"] == 0
    assert not translate("false").accepts_lasso([], [set()])
    assert translate("true").accepts_lasso([], [set()])


def test_x_chain_needs_three_states():
    aut = translate("X X a")
    assert aut.num_states == 4  # XXa, Xa, a, tt
    assert aut.accepts_lasso([set(), set(), {"a"}], [set()])
    assert not aut.accepts_lasso([set(), {"a"}, set()], [set()])


def test_successors_use_only_mentioned_propositions():
    """A state's edges are computed over the APs it mentions, not the whole alphabet."""
    props = [f"p{i:02d}" for i in range(14)]
    text = props[-1]
    for p in reversed(props[:-1]):
        text = f"{p} & X({text})"
    aut = translate(f"({text}) & G F q")
    assert len(aut.aps) == 15
    widest = max(c.bit_count() for row in aut.edges for e in row for c, _ in e.guard)
    assert widest <= 2  # each state reads its own p_i (and q), never all 15 propositions
    assert aut.accepts_lasso([{p} for p in props], [{"q"}])
    assert not aut.accepts_lasso([{p} for p in props[:-1]], [{"q"}])


def test_too_many_propositions_in_one_state_is_a_clear_error():
    text = " & ".join(f"G F p{i}" for i in range(20))
    with pytest.raises(TranslationLimitError, match="20 propositions"):
        translate(text)


def test_accepts_formula_objects_and_text_alike():
    assert translate("G F a").stats() == translate(parse("GFa")).stats()
