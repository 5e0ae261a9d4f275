"""Exact LTL semantics on lasso words prefix · cycle^ω.

Independent of the translator (no after-function, no automata): each subformula is
evaluated at every position of the finite lasso graph, the until-family as least and
the release-family as greatest fixpoints of x = b ∨ (a ∧ X x). It is the test oracle.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from ltlrl.logic import formula as fm
from ltlrl.logic.formula import Formula

Letter = Iterable[str]


def _fixpoint(a: list[bool], b: list[bool], nxt: list[int], least: bool) -> list[bool]:
    """Solve x_i = b_i ∨ (a_i ∧ x_{nxt(i)}) on the lasso graph."""
    n = len(b)
    x = [least is False] * n
    for _ in range(n + 1):
        changed = False
        for i in range(n - 1, -1, -1):
            v = b[i] or (a[i] and x[nxt[i]])
            if v != x[i]:
                x[i] = v
                changed = True
        if not changed:
            break
    return x


def evaluate_lasso(f: Formula, prefix: Sequence[Letter], cycle: Sequence[Letter]) -> list[bool]:
    """Truth value of ``f`` at each position 0 .. len(prefix)+len(cycle)-1."""
    if not cycle:
        raise ValueError("a lasso needs a non-empty cycle")
    word = [frozenset(s) for s in list(prefix) + list(cycle)]
    n = len(word)
    nxt = list(range(1, n)) + [len(prefix)]
    values: dict[Formula, list[bool]] = {}
    for g in f.subformulas():
        k = g.kind
        ch = [values[c] for c in g.children]
        if k == fm.TRUE:
            v = [True] * n
        elif k == fm.FALSE:
            v = [False] * n
        elif k == fm.AP:
            v = [g.name in w for w in word]
        elif k == fm.NOT:
            v = [not x for x in ch[0]]
        elif k == fm.AND:
            v = [all(c[i] for c in ch) for i in range(n)]
        elif k == fm.OR:
            v = [any(c[i] for c in ch) for i in range(n)]
        elif k == fm.IMPLIES:
            v = [(not p) or q for p, q in zip(*ch)]
        elif k == fm.EQUIV:
            v = [p == q for p, q in zip(*ch)]
        elif k == fm.XOR:
            v = [p != q for p, q in zip(*ch)]
        elif k == fm.NEXT:
            v = [ch[0][nxt[i]] for i in range(n)]
        elif k == fm.FINALLY:
            v = _fixpoint([True] * n, ch[0], nxt, least=True)
        elif k == fm.GLOBALLY:
            v = _fixpoint(ch[0], [False] * n, nxt, least=False)
        elif k == fm.UNTIL:
            v = _fixpoint(ch[0], ch[1], nxt, least=True)
        elif k == fm.WEAK_UNTIL:
            v = _fixpoint(ch[0], ch[1], nxt, least=False)
        elif k == fm.RELEASE:  # a R b = b W (a ∧ b)
            v = _fixpoint(ch[1], [p and q for p, q in zip(*ch)], nxt, least=False)
        elif k == fm.STRONG_RELEASE:  # a M b = b U (a ∧ b)
            v = _fixpoint(ch[1], [p and q for p, q in zip(*ch)], nxt, least=True)
        else:  # pragma: no cover - every kind is listed above
            raise ValueError(f"unknown operator {k}")
        values[g] = v
    return values[f]


def holds_lasso(f: Formula, prefix: Sequence[Letter], cycle: Sequence[Letter]) -> bool:
    """Whether the infinite word prefix · cycle^ω satisfies ``f``."""
    return evaluate_lasso(f, prefix, cycle)[0]
