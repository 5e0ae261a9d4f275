"""Language-preserving rewrites that shrink automata (applied to NNF formulas).

Only equivalences that merge operands under one temporal operator are used:
G x ∧ G y ≡ G(x ∧ y), FG x ∧ FG y ≡ FG(x ∧ y), X x ∧ X y ≡ X(x ∧ y), and dually
F x ∨ F y ≡ F(x ∨ y), GF x ∨ GF y ≡ GF(x ∨ y), X x ∨ X y ≡ X(x ∨ y). They keep the
formula in NNF and avoid propositional blow-up on conjunctions of many FG (or
disjunctions of many GF) obligations.
"""

from __future__ import annotations

from functools import cache

from ltlrl.logic import formula as fm
from ltlrl.logic.formula import Formula


def _is_fg(f: Formula) -> bool:
    return f.kind == fm.FINALLY and f.operand.kind == fm.GLOBALLY


def _is_gf(f: Formula) -> bool:
    return f.kind == fm.GLOBALLY and f.operand.kind == fm.FINALLY


def _merge(children, junction):
    """Group operands by the operator shape they share and merge each group."""
    conj = junction is fm.And
    shapes = (
        [
            (lambda f: f.kind == fm.GLOBALLY and not _is_gf(f), lambda f: f.operand, fm.G),
            (_is_fg, lambda f: f.operand.operand, lambda x: fm.F(fm.G(x))),
            (lambda f: f.kind == fm.NEXT, lambda f: f.operand, fm.X),
        ]
        if conj
        else [
            (lambda f: f.kind == fm.FINALLY and not _is_fg(f), lambda f: f.operand, fm.F),
            (_is_gf, lambda f: f.operand.operand, lambda x: fm.G(fm.F(x))),
            (lambda f: f.kind == fm.NEXT, lambda f: f.operand, fm.X),
        ]
    )
    rest = list(children)
    out = []
    for test, body, wrap in shapes:
        group = [f for f in rest if test(f)]
        if len(group) > 1:
            rest = [f for f in rest if not test(f)]
            out.append(wrap(simplify(junction(*(body(f) for f in group)))))
    return junction(*(rest + out))


@cache
def simplify(f: Formula) -> Formula:
    """An equivalent NNF formula with merged G/FG/X conjuncts and F/GF/X disjuncts."""
    if not f.children:
        return f
    children = [simplify(c) for c in f.children]
    if f.kind in (fm.AND, fm.OR):
        g = fm.rebuild(f.kind, children)
        if g.kind != f.kind:
            return simplify(g) if g is not f else g
        return _merge(g.children, fm.And if f.kind == fm.AND else fm.Or)
    return fm.rebuild(f.kind, children)
