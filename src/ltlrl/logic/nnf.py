"""Negation normal form and the syntactic safety / co-safety fragments."""

from __future__ import annotations

from collections.abc import Callable
from functools import cache

from ltlrl.logic import formula as fm
from ltlrl.logic.formula import Formula

_DUAL: dict[str, Callable[..., Formula]] = {
    fm.AND: fm.Or,
    fm.OR: fm.And,
    fm.NEXT: fm.X,
    fm.FINALLY: fm.G,
    fm.GLOBALLY: fm.F,
    fm.UNTIL: fm.R,
    fm.RELEASE: fm.U,
    fm.WEAK_UNTIL: fm.M,
    fm.STRONG_RELEASE: fm.W,
}


@cache
def nnf(f: Formula, negate: bool = False) -> Formula:
    """``f`` (or ``¬f``) with negations on atoms only and no ->, <->, ^."""
    k = f.kind
    if k == fm.TRUE:
        return fm.ff if negate else fm.tt
    if k == fm.FALSE:
        return fm.tt if negate else fm.ff
    if k == fm.AP:
        return fm.Not(f) if negate else f
    if k == fm.NOT:
        return nnf(f.operand, not negate)
    if k == fm.IMPLIES:
        return nnf(fm.Or(fm.Not(f.left), f.right), negate)
    if k == fm.EQUIV:
        a, b = f.children
        return nnf(fm.Or(fm.And(a, b), fm.And(fm.Not(a), fm.Not(b))), negate)
    if k == fm.XOR:
        a, b = f.children
        return nnf(fm.Or(fm.And(a, fm.Not(b)), fm.And(fm.Not(a), b)), negate)
    children = [nnf(c, negate) for c in f.children]
    if negate:
        return _DUAL[k](*children)
    return fm.rebuild(k, children)


_MU_OPS = {fm.UNTIL, fm.STRONG_RELEASE, fm.FINALLY}
_NU_OPS = {fm.WEAK_UNTIL, fm.RELEASE, fm.GLOBALLY}
_PROP_OPS = {fm.TRUE, fm.FALSE, fm.AP, fm.NOT, fm.AND, fm.OR, fm.NEXT}


@cache
def is_cosafety(f: Formula) -> bool:
    """Syntactically co-safety (μLTL) for an NNF formula: no W, R, G."""
    if f.kind in _NU_OPS:
        return False
    return all(is_cosafety(c) for c in f.children)


@cache
def is_safety(f: Formula) -> bool:
    """Syntactically safety (νLTL) for an NNF formula: no U, M, F."""
    if f.kind in _MU_OPS:
        return False
    return all(is_safety(c) for c in f.children)


def is_propositional(f: Formula) -> bool:
    """No temporal operator at all."""
    boolean = (_PROP_OPS - {fm.NEXT}) | {fm.IMPLIES, fm.EQUIV, fm.XOR}
    return all(g.kind in boolean for g in f.subformulas())


def is_nnf(f: Formula) -> bool:
    for g in f.subformulas():
        if g.kind in (fm.IMPLIES, fm.EQUIV, fm.XOR):
            return False
        if g.kind == fm.NOT and g.operand.kind != fm.AP:
            return False
    return True
