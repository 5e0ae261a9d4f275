"""A naive LTL evaluator on lasso words, written from the textbook definitions.

It shares nothing with ``ltlrl.logic.semantics`` (no fixpoints): every temporal operator
is decided by walking the run of positions from ``i`` for ``n`` steps, which visits every
position reachable from ``i`` on a lasso of ``n`` positions, and quantifying over it
directly. Used as a second opinion on ``evaluate_lasso``.
"""

from __future__ import annotations

from ltlrl.logic import formula as fm
from ltlrl.logic.formula import Formula


def successors(prefix_len: int, n: int) -> list[int]:
    return [i + 1 if i + 1 < n else prefix_len for i in range(n)]


def run(i: int, nxt: list[int]) -> list[int]:
    """Positions i, nxt(i), nxt(nxt(i)), ... : n of them cover all that ever occur."""
    out = []
    for _ in range(len(nxt)):
        out.append(i)
        i = nxt[i]
    return out


def apply_op(kind: str, vals: list[list[bool]], nxt: list[int], i: int) -> bool:
    """Truth of ``kind`` applied to operands with truth vectors ``vals``, at position i."""
    if kind == fm.NOT:
        return not vals[0][i]
    if kind == fm.AND:
        return all(v[i] for v in vals)
    if kind == fm.OR:
        return any(v[i] for v in vals)
    if kind == fm.IMPLIES:
        return (not vals[0][i]) or vals[1][i]
    if kind == fm.EQUIV:
        return vals[0][i] == vals[1][i]
    if kind == fm.XOR:
        return vals[0][i] != vals[1][i]
    path = run(i, nxt)
    if kind == fm.NEXT:
        return vals[0][nxt[i]]
    if kind == fm.FINALLY:
        return any(vals[0][p] for p in path)
    if kind == fm.GLOBALLY:
        return all(vals[0][p] for p in path)
    a, b = vals
    # a U b: some k with b at path[k] and a at path[0..k-1].
    until = any(b[path[k]] and all(a[p] for p in path[:k]) for k in range(len(path)))
    if kind == fm.UNTIL:
        return until
    if kind == fm.WEAK_UNTIL:  # a W b = a U b  or  G a
        return until or all(a[p] for p in path)
    if kind == fm.RELEASE:  # for every k: b at path[k], or a at some earlier j < k
        return all(b[path[k]] or any(a[p] for p in path[:k]) for k in range(len(path)))
    if kind == fm.STRONG_RELEASE:  # some k with a and b at path[k] and b before it
        return any(
            a[path[k]] and b[path[k]] and all(b[p] for p in path[:k]) for k in range(len(path))
        )
    raise ValueError(kind)


def naive_evaluate(f: Formula, prefix, cycle) -> list[bool]:
    """Truth of ``f`` at every position of the lasso prefix . cycle^omega."""
    word = [frozenset(s) for s in list(prefix) + list(cycle)]
    n = len(word)
    nxt = successors(len(prefix), n)
    memo: dict[Formula, list[bool]] = {}

    def ev(g: Formula) -> list[bool]:
        if g not in memo:
            if g.kind == fm.TRUE:
                memo[g] = [True] * n
            elif g.kind == fm.FALSE:
                memo[g] = [False] * n
            elif g.kind == fm.AP:
                memo[g] = [g.name in w for w in word]
            else:
                vals = [ev(c) for c in g.children]
                memo[g] = [apply_op(g.kind, vals, nxt, i) for i in range(n)]
        return memo[g]

    return ev(f)


def naive_holds(f: Formula, prefix, cycle) -> bool:
    return naive_evaluate(f, prefix, cycle)[0]
