"""LTL formulas as immutable, hash-consed values.

Every formula is built through the smart constructors below, which apply only trivial
LTL equivalences (constants, idempotence, flattening, a canonical operand order). Two
structurally equal formulas are therefore the *same object*, so ``is``/``==`` is
syntactic identity and formulas are cheap dictionary keys (the translator relies on
this for its "ψ ∈ X" tests).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator

# Operator kinds. Binary temporal operators take (left, right) in Spot's order.
TRUE, FALSE, AP, NOT, AND, OR, IMPLIES, EQUIV, XOR = (
    "true",
    "false",
    "ap",
    "!",
    "&",
    "|",
    "->",
    "<->",
    "^",
)
NEXT, FINALLY, GLOBALLY = "X", "F", "G"
UNTIL, RELEASE, WEAK_UNTIL, STRONG_RELEASE = "U", "R", "W", "M"

UNARY_TEMPORAL = (NEXT, FINALLY, GLOBALLY)
BINARY_TEMPORAL = (UNTIL, RELEASE, WEAK_UNTIL, STRONG_RELEASE)
_COMMUTATIVE = (AND, OR, EQUIV, XOR)

# Printing precedence, Spot's (higher binds tighter).
_PRECEDENCE = {
    IMPLIES: 1,
    EQUIV: 1,
    OR: 2,
    XOR: 3,
    AND: 4,
    UNTIL: 5,
    RELEASE: 5,
    WEAK_UNTIL: 5,
    STRONG_RELEASE: 5,
    NOT: 6,
    NEXT: 6,
    FINALLY: 6,
    GLOBALLY: 6,
}
_PLAIN_ATOM = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_KEYWORDS = {"true", "false", "U", "R", "W", "M", "V", "X", "F", "G", "xor"}


class Formula:
    """An LTL formula node. Build with the module's constructors, never directly."""

    __slots__ = ("kind", "children", "name", "_str", "_hash", "__weakref__")

    kind: str
    children: tuple[Formula, ...]
    name: str | None

    def __init__(self, kind: str, children: tuple[Formula, ...], name: str | None):
        self.kind = kind
        self.children = children
        self.name = name
        self._str: str | None = None
        self._hash = hash((kind, children, name))

    # Identity semantics: hash-consing makes structural equality object identity.
    def __hash__(self) -> int:
        return self._hash

    def __eq__(self, other: object) -> bool:
        return self is other

    def __reduce__(self):
        return (_intern, (self.kind, self.children, self.name))

    def __setattr__(self, key, value):
        if key != "_str" and hasattr(self, "_hash"):
            raise AttributeError("Formula is immutable")
        object.__setattr__(self, key, value)

    def __delattr__(self, key):
        raise AttributeError("Formula is immutable")

    # Convenience accessors -------------------------------------------------------
    @property
    def left(self) -> Formula:
        return self.children[0]

    @property
    def right(self) -> Formula:
        return self.children[1]

    @property
    def operand(self) -> Formula:
        return self.children[0]

    def __str__(self) -> str:
        if self._str is None:
            self._str = _to_spot(self)
        return self._str

    def __repr__(self) -> str:
        return f"parse({str(self)!r})"

    def __and__(self, other: Formula) -> Formula:
        return And(self, other)

    def __or__(self, other: Formula) -> Formula:
        return Or(self, other)

    def __invert__(self) -> Formula:
        return Not(self)

    def subformulas(self) -> Iterator[Formula]:
        """Every distinct subformula, children before parents."""
        seen: set[Formula] = set()
        stack: list[tuple[Formula, bool]] = [(self, False)]
        while stack:
            f, expanded = stack.pop()
            if expanded:
                yield f
                continue
            if f in seen:
                continue
            seen.add(f)
            stack.append((f, True))
            stack.extend((c, False) for c in reversed(f.children))

    def atoms(self) -> tuple[str, ...]:
        """The atomic propositions, sorted by name."""
        return tuple(
            sorted({f.name for f in self.subformulas() if f.kind == AP and f.name is not None})
        )

    def size(self) -> int:
        return sum(1 for _ in self.subformulas())


_TABLE: dict[tuple, Formula] = {}


def _intern(kind: str, children: tuple[Formula, ...], name: str | None = None) -> Formula:
    key = (kind, children, name)
    f = _TABLE.get(key)
    if f is None:
        f = Formula(kind, children, name)
        _TABLE[key] = f
    return f


def _order(fs) -> tuple[Formula, ...]:
    return tuple(sorted(set(fs), key=str))


# ---------------------------------------------------------------------------------
# Smart constructors
# ---------------------------------------------------------------------------------

tt = _intern(TRUE, ())
ff = _intern(FALSE, ())


def ap(name: str) -> Formula:
    """An atomic proposition."""
    if not isinstance(name, str) or not name:
        raise ValueError("an atomic proposition needs a non-empty name")
    return _intern(AP, (), name)


def Not(f: Formula) -> Formula:
    if f is tt:
        return ff
    if f is ff:
        return tt
    if f.kind == NOT:
        return f.operand
    return _intern(NOT, (f,))


def _nary(kind: str, unit: Formula, zero: Formula, fs) -> Formula:
    flat: set[Formula] = set()
    for f in fs:
        if f is zero:
            return zero
        if f is unit:
            continue
        if f.kind == kind:
            flat.update(f.children)
        else:
            flat.add(f)
    for f in flat:
        if f.kind == NOT and f.operand in flat:
            return zero
    if not flat:
        return unit
    if len(flat) == 1:
        return next(iter(flat))
    return _intern(kind, _order(flat))


def And(*fs: Formula) -> Formula:
    return _nary(AND, tt, ff, fs)


def Or(*fs: Formula) -> Formula:
    return _nary(OR, ff, tt, fs)


def Implies(a: Formula, b: Formula) -> Formula:
    if a is tt:
        return b
    if a is ff or b is tt or a is b:
        return tt
    if b is ff:
        return Not(a)
    return _intern(IMPLIES, (a, b))


def Equiv(a: Formula, b: Formula) -> Formula:
    if a is b:
        return tt
    if a is tt:
        return b
    if b is tt:
        return a
    if a is ff:
        return Not(b)
    if b is ff:
        return Not(a)
    return _intern(EQUIV, _order((a, b)))


def Xor(a: Formula, b: Formula) -> Formula:
    if a is b:
        return ff
    if a is ff:
        return b
    if b is ff:
        return a
    if a is tt:
        return Not(b)
    if b is tt:
        return Not(a)
    return _intern(XOR, _order((a, b)))


def X(f: Formula) -> Formula:
    if f is tt or f is ff:
        return f
    return _intern(NEXT, (f,))


def F(f: Formula) -> Formula:
    if f is tt or f is ff or f.kind == FINALLY:
        return f
    return _intern(FINALLY, (f,))


def G(f: Formula) -> Formula:
    if f is tt or f is ff or f.kind == GLOBALLY:
        return f
    return _intern(GLOBALLY, (f,))


def U(a: Formula, b: Formula) -> Formula:
    if b is tt or b is ff or a is ff or a is b:
        return b
    if a is tt:
        return F(b)
    return _intern(UNTIL, (a, b))


def R(a: Formula, b: Formula) -> Formula:
    if b is tt or b is ff or a is tt or a is b:
        return b
    if a is ff:
        return G(b)
    return _intern(RELEASE, (a, b))


def W(a: Formula, b: Formula) -> Formula:
    if b is tt or a is tt:
        return tt
    if a is ff or a is b:
        return b
    if b is ff:
        return G(a)
    return _intern(WEAK_UNTIL, (a, b))


def M(a: Formula, b: Formula) -> Formula:
    if a is ff or b is ff:
        return ff
    if a is tt or a is b:
        return b
    if b is tt:
        return F(a)
    return _intern(STRONG_RELEASE, (a, b))


CONSTRUCTORS: dict[str, Callable[..., Formula]] = {
    NOT: Not,
    AND: And,
    OR: Or,
    IMPLIES: Implies,
    EQUIV: Equiv,
    XOR: Xor,
    NEXT: X,
    FINALLY: F,
    GLOBALLY: G,
    UNTIL: U,
    RELEASE: R,
    WEAK_UNTIL: W,
    STRONG_RELEASE: M,
}


def rebuild(kind: str, children) -> Formula:
    """Apply the constructor of ``kind`` to new children."""
    return CONSTRUCTORS[kind](*children)


# ---------------------------------------------------------------------------------
# Printing in Spot syntax
# ---------------------------------------------------------------------------------


def quote_atom(name: str) -> str:
    """An atom as Spot writes it: bare when that re-reads as the same atom."""
    bare = (
        _PLAIN_ATOM.match(name)
        and name not in _KEYWORDS
        and not (name[0] in "FGX" and not (len(name) > 1 and name[1].isdigit()))
    )
    if bare:
        return name
    return '"' + name.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _to_spot(f: Formula) -> str:
    k = f.kind
    if k == TRUE:
        return "true"
    if k == FALSE:
        return "false"
    if k == AP:
        assert f.name is not None
        return quote_atom(f.name)
    prec = _PRECEDENCE[k]
    if k in (NOT, NEXT, FINALLY, GLOBALLY):
        c = f.operand
        inner = str(c)
        if c.children and _PRECEDENCE[c.kind] < prec:
            inner = f"({inner})"
        sep = "" if k == NOT else " "
        return f"{k}{sep}{inner}"
    parts = []
    n = len(f.children)
    for i, c in enumerate(f.children):
        s = str(c)
        if c.children:
            cp = _PRECEDENCE[c.kind]
            # Binary temporal operators and -> / <-> are right-associative in Spot, so
            # a same-kind child needs parentheses unless it is the last operand. & and |
            # are flattened (never a same-kind child); ^ is binary and left-associative,
            # so a same-kind child needs parentheses unless it is the first operand.
            right_assoc = k in BINARY_TEMPORAL or k in (IMPLIES, EQUIV)
            same_kind_needs = i < n - 1 if right_assoc else i > 0
            need = cp < prec or (cp == prec and (c.kind != k or same_kind_needs))
            if need:
                s = f"({s})"
        parts.append(s)
    return f" {k} ".join(parts)
