"""Hypothesis strategies shared by the test folders: random LTL formulas and lasso words.

``formulas()`` builds formulas through the smart constructors (so the results are the
canonical hash-consed values) using every operator of ``ltlrl.logic``; ``lassos()`` draws
``(prefix, cycle)`` pairs of lists of sets of atom names for ``holds_lasso``.
"""

from __future__ import annotations

from functools import cache

from hypothesis import strategies as st

from ltlrl.logic import formula as fm

#: Plain atoms for semantic tests.
ATOMS: tuple[str, ...] = ("a", "b", "c")
#: Atoms whose printing is delicate: digits, spaces, operator letters, keyword prefixes.
ODD_ATOMS: tuple[str, ...] = ("Base1", "x y", "F1", "G", "true1", "X1", "_x", "S2", "U", 'q"\\')
ALL_ATOMS: tuple[str, ...] = ATOMS + ODD_ATOMS

UNARY = (fm.Not, fm.X, fm.F, fm.G)
BINARY = (fm.Implies, fm.Equiv, fm.Xor, fm.U, fm.R, fm.W, fm.M)
NARY = (fm.And, fm.Or)


@cache
def formulas(atoms: tuple[str, ...] = ATOMS, max_depth: int = 5) -> st.SearchStrategy:
    """Formulas over ``atoms`` of nesting depth at most ``max_depth``, every operator."""
    atoms = tuple(atoms)
    # Constants are mostly simplified away by the constructors; keep them rare.
    leaves = st.sampled_from(tuple(fm.ap(a) for a in atoms) * 3 + (fm.tt, fm.ff))
    if max_depth <= 0:
        return leaves
    sub = formulas(atoms, max_depth - 1)
    unary = st.builds(lambda op, f: op(f), st.sampled_from(UNARY), sub)
    binary = st.builds(lambda op, f, g: op(f, g), st.sampled_from(BINARY), sub, sub)
    nary = st.builds(
        lambda op, fs: op(*fs), st.sampled_from(NARY), st.lists(sub, min_size=2, max_size=3)
    )
    # Leaves come first so that shrinking heads for small formulas; operators are
    # weighted up so that typical examples nest several levels deep.
    return st.one_of(leaves, unary, unary, binary, binary, binary, nary)


def letters(atoms: tuple[str, ...] = ATOMS) -> st.SearchStrategy:
    """A letter: the set of atoms true at one position."""
    return st.frozensets(st.sampled_from(tuple(atoms)))


def lassos(
    atoms: tuple[str, ...] = ATOMS, max_prefix: int = 3, max_cycle: int = 3
) -> st.SearchStrategy:
    """``(prefix, cycle)``: ``len(prefix) <= max_prefix``, ``1 <= len(cycle) <= max_cycle``."""
    letter = letters(atoms)
    return st.tuples(
        st.lists(letter, min_size=0, max_size=max_prefix),
        st.lists(letter, min_size=1, max_size=max_cycle),
    )
