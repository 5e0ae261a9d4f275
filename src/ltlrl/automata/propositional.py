"""The propositional layer of the translator: formulas modulo propositional equivalence.

A propositional view of an NNF formula treats every temporal subformula as an opaque
atom; only the literals ``a`` and ``¬a`` are complementary. A value is a DNF in Blake
canonical form (the set of all prime implicants), which is unique per Boolean function,
so DNF equality is propositional equivalence and a DNF is its own hash key.

Encoding: atoms are small integers, clauses are int bitmasks over atoms, a DNF is a
frozenset of clauses. Atom 2i is the literal ``ap_i`` and 2i+1 is ``¬ap_i``; temporal
atoms follow. This makes the complement of a clause's literals a bit swap.
"""

from __future__ import annotations

from ltlrl.logic import formula as fm
from ltlrl.logic.formula import Formula
from ltlrl.logic.nnf import is_cosafety, is_safety

DNF = frozenset  # frozenset[int]: a set of clauses, each an int bitmask over atoms
TRUE: frozenset[int] = frozenset({0})
FALSE: frozenset[int] = frozenset()

_MU = (fm.UNTIL, fm.STRONG_RELEASE, fm.FINALLY)
_NU = (fm.WEAK_UNTIL, fm.RELEASE, fm.GLOBALLY)


def _bits(mask: int):
    while mask:
        low = mask & -mask
        yield low.bit_length() - 1
        mask ^= low


class Propositional:
    """Atom table and memoised operations for one translation (one AP list)."""

    def __init__(self, aps: tuple[str, ...]):
        self.aps = aps
        n = len(aps)
        self.lit_mask = (1 << (2 * n)) - 1
        self.even = int("01" * n, 2) if n else 0  # positive literal bits
        self.atoms: list[Formula] = []
        self.index: dict[Formula, int] = {}
        for a in aps:
            self._add(fm.ap(a))
            self._add(fm.Not(fm.ap(a)))
        self.safe_mask = self.lit_mask  # atoms that are syntactically safety
        self.cosafe_mask = self.lit_mask
        self._dnf: dict[Formula, frozenset[int]] = {}
        self._unfold_atom: dict[int, frozenset[int]] = {}
        self._unfold_formula: dict[Formula, frozenset[int]] = {}
        self._step_clause: dict[int, frozenset[int]] = {}
        self._succ: dict[frozenset[int], frozenset[int]] = {}
        self._canon: dict[frozenset[int], frozenset[int]] = {}
        self._mu: dict[int, frozenset[Formula]] = {}
        self._nu: dict[int, frozenset[Formula]] = {}

    # -- atoms -------------------------------------------------------------------
    def _add(self, f: Formula) -> int:
        i = len(self.atoms)
        self.atoms.append(f)
        self.index[f] = i
        return i

    def atom(self, f: Formula) -> int:
        """The atom index of a literal or temporal NNF formula."""
        i = self.index.get(f)
        if i is None:
            i = self._add(f)
            bit = 1 << i
            if is_safety(f):
                self.safe_mask |= bit
            if is_cosafety(f):
                self.cosafe_mask |= bit
        return i

    def complement(self, clause: int) -> int:
        """Bits of the complementary literals of a clause's literals."""
        lits = clause & self.lit_mask
        return ((lits & self.even) << 1) | ((lits >> 1) & self.even)

    # -- Boolean operations in Blake canonical form -----------------------------
    def canon(self, clauses) -> frozenset[int]:
        key = clauses if isinstance(clauses, frozenset) else frozenset(clauses)
        hit = self._canon.get(key)
        if hit is not None:
            return hit
        cs = [c for c in key if not (c & self.complement(c))]
        cs.sort(key=lambda c: c.bit_count())
        kept: list[int] = []
        for c in cs:  # absorption: keep c unless a kept (smaller) clause is a subset
            if not any(k & ~c == 0 for k in kept):
                kept.append(c)
        result = set(kept)
        if any(c & self.lit_mask for c in kept) and len(kept) > 1:
            work = list(kept)
            while work:
                c1 = work.pop()
                if c1 not in result:
                    continue
                comp1 = self.complement(c1)
                for c2 in list(result):
                    clash = c2 & comp1
                    if not clash or clash & (clash - 1):
                        continue
                    both = clash | self.complement(clash)
                    r = (c1 | c2) & ~both
                    if any(s & ~r == 0 for s in result):
                        continue
                    result = {s for s in result if r & ~s != 0}
                    result.add(r)
                    work.append(r)
                    if c1 not in result:
                        break
        out = frozenset(result)
        self._canon[key] = out
        return out

    def _absorb(self, clauses: set[int]) -> frozenset[int]:
        """Drop contradictory clauses and clauses that contain another clause."""
        cs = sorted((c for c in clauses if not (c & self.complement(c))), key=int.bit_count)
        kept: list[int] = []
        for c in cs:
            if not any(k & ~c == 0 for k in kept):
                kept.append(c)
        return frozenset(kept)

    def or_(self, *ds: frozenset[int]) -> frozenset[int]:
        if any(d == TRUE for d in ds):
            return TRUE
        return self.canon(frozenset().union(*ds))

    def and_(self, *ds: frozenset[int]) -> frozenset[int]:
        acc = TRUE
        for d in ds:
            if not d:
                return FALSE
            if d == TRUE:
                continue
            if acc == TRUE:
                acc = d
                continue
            # Nelson/Blake: multiplying two Blake canonical forms and absorbing gives the
            # Blake canonical form of the conjunction; no consensus step is needed.
            acc = self._absorb({a | b for a in acc for b in d})
            if not acc:
                return FALSE
        return acc

    def irredundant(self, d: frozenset[int]) -> list[int]:
        """An irredundant subset of the prime implicants of ``d`` covering the same function.

        Consensus clauses such as G a ∧ G b (from a ∧ G a and ¬a ∧ G b) are dropped when
        the others cover them, so that they do not glue unrelated clause groups. Temporal
        atoms occur only positively, so c ⇒ D' reduces to a tautology test over the
        literals of the clauses of D' whose temporal atoms all occur in c.
        """
        kept = sorted(d, key=lambda c: (-c.bit_count(), c))
        lit = self.lit_mask
        i = 0
        while i < len(kept):
            c = kept[i]
            others = kept[:i] + kept[i + 1 :]
            ct, cl = c & ~lit, c & lit
            ccomp = self.complement(cl)
            cof = [o & lit & ~cl for o in others if (o & ~lit) & ~ct == 0 and not o & ccomp]
            if cof and self.canon(frozenset(cof)) == TRUE:
                kept.pop(i)
            else:
                i += 1
        return kept

    @staticmethod
    def implies(d1: frozenset[int], d2: frozenset[int]) -> bool:
        """d1 ⇒ d2 propositionally (exact because d2 is in Blake canonical form)."""
        return all(any(p & ~c == 0 for p in d2) for c in d1)

    # -- formulas <-> DNFs ---------------------------------------------------------
    def dnf(self, f: Formula) -> frozenset[int]:
        """The propositional view of an NNF formula (temporal subformulas opaque)."""
        hit = self._dnf.get(f)
        if hit is not None:
            return hit
        k = f.kind
        if k == fm.TRUE:
            d = TRUE
        elif k == fm.FALSE:
            d = FALSE
        elif k == fm.AND:
            d = self.and_(*(self.dnf(c) for c in f.children))
        elif k == fm.OR:
            d = self.or_(*(self.dnf(c) for c in f.children))
        else:
            d = frozenset({1 << self.atom(f)})
        self._dnf[f] = d
        return d

    def formula(self, d: frozenset[int]) -> Formula:
        return fm.Or(*(self.clause_formula(c) for c in d))

    def clause_formula(self, c: int) -> Formula:
        return fm.And(*(self.atoms[i] for i in _bits(c)))

    # -- unfold and step (Owl's successor: unfold(temporalStep(q, σ))) --------------
    def unfold_formula(self, f: Formula) -> frozenset[int]:
        hit = self._unfold_formula.get(f)
        if hit is not None:
            return hit
        k = f.kind
        if k == fm.AND:
            d = self.and_(*(self.unfold_formula(c) for c in f.children))
        elif k == fm.OR:
            d = self.or_(*(self.unfold_formula(c) for c in f.children))
        elif k in (fm.TRUE, fm.FALSE, fm.AP, fm.NOT):
            d = self.dnf(f)
        else:
            d = self.unfold_atom(self.atom(f))
        self._unfold_formula[f] = d
        return d

    def unfold_atom(self, i: int) -> frozenset[int]:
        hit = self._unfold_atom.get(i)
        if hit is not None:
            return hit
        f = self.atoms[i]
        me = frozenset({1 << i})
        k = f.kind
        uf = self.unfold_formula
        if k == fm.FINALLY:
            d = self.or_(uf(f.operand), me)
        elif k == fm.GLOBALLY:
            d = self.and_(uf(f.operand), me)
        elif k in (fm.UNTIL, fm.WEAK_UNTIL):
            d = self.or_(uf(f.right), self.and_(uf(f.left), me))
        elif k in (fm.RELEASE, fm.STRONG_RELEASE):
            d = self.and_(uf(f.right), self.or_(uf(f.left), me))
        else:  # literals and X-atoms are left alone
            d = me
        self._unfold_atom[i] = d
        return d

    def unfold(self, d: frozenset[int]) -> frozenset[int]:
        return self.or_(*(self.and_(*(self.unfold_atom(i) for i in _bits(c))) for c in d))

    def false_literals(self, letter: int) -> int:
        """Bits of the literal atoms that are false under ``letter`` (a bitmask of APs)."""
        mask = 0
        for i in range(len(self.aps)):
            mask |= 1 << (2 * i + 1) if letter >> i & 1 else 1 << (2 * i)
        return mask

    def _step_temporal(self, tmask: int) -> frozenset[int]:
        """unfold(step(clause)) for a clause whose literals already held."""
        hit = self._step_clause.get(tmask)
        if hit is not None:
            return hit
        parts = []
        for i in _bits(tmask):
            f = self.atoms[i]
            if f.kind == fm.NEXT:
                parts.append(self.unfold_formula(f.operand))
            else:
                parts.append(self.unfold_atom(i))
        d = self.and_(*parts)
        self._step_clause[tmask] = d
        return d

    def successor(self, q: frozenset[int], false_lits: int) -> frozenset[int]:
        """unfold(step(q, σ)) where ``false_lits`` = false_literals(σ)."""
        surviving = frozenset(c & ~self.lit_mask for c in q if not c & false_lits)
        hit = self._succ.get(surviving)
        if hit is None:
            hit = self.or_(*(self._step_temporal(t) for t in surviving))
            self._succ[surviving] = hit
        return hit

    def care_aps(self, d: frozenset[int]) -> int:
        """Bitmask of the APs whose literals occur in ``d``."""
        lits = 0
        for c in d:
            lits |= c
        lits &= self.lit_mask
        lits = (lits | (lits >> 1)) & self.even
        out = 0
        i = 0
        while lits:
            if lits & 1:
                out |= 1 << i
            lits >>= 2
            i += 1
        return out

    # -- syntactic classes of DNFs ------------------------------------------------
    def is_safety(self, d: frozenset[int]) -> bool:
        return all(c & ~self.safe_mask == 0 for c in d)

    def is_cosafety(self, d: frozenset[int]) -> bool:
        return all(c & ~self.cosafe_mask == 0 for c in d)

    def clause_is_cosafety(self, c: int) -> bool:
        return c & ~self.cosafe_mask == 0

    def mu(self, c: int) -> frozenset[Formula]:
        """μ-subformulas (U, M, F) of a clause's atoms, nested included."""
        return self._fixpoints(c, self._mu, _MU)

    def nu(self, c: int) -> frozenset[Formula]:
        """ν-subformulas (W, R, G) of a clause's atoms, nested included."""
        return self._fixpoints(c, self._nu, _NU)

    def _fixpoints(self, c: int, memo: dict, kinds) -> frozenset[Formula]:
        hit = memo.get(c)
        if hit is None:
            hit = frozenset(
                g
                for i in _bits(c & ~self.lit_mask)
                for g in self.atoms[i].subformulas()
                if g.kind in kinds
            )
            memo[c] = hit
        return hit
