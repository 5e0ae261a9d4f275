"""An independent Pmax oracle: Storm's own LTL model checking on a PL-MDP.

The PL-MDP is encoded as an ordinary labelled MDP whose states are the pairs (s, l) of an
MDP state and one of its label entries (state s's label distribution, entry by entry).
Pair (s, l) carries exactly the propositions of l; from (s, l) action a leads to (s', l')
with probability p_S(s, a, s') * p_L(s', l'). A run of this MDP visits (s0, l0) (s1, l1)
... and its word is l0 l1 ..., the PL-MDP's word (the automaton reads the label of the
state being left). The scheduler sees l before it acts, so

    Pmax(s0) = sum_l p_L(s0, l) * Pmax((s0, l))

exactly, or Pmax((s0, l0)) when the model fixes the initial label l0. Storm checks
``Pmax=? [ phi ]`` for the LTL path formula phi (Storm translates LTL with Spot).

Storm's property parser knows ``! & | X F G U`` only, and labels must be written
``"name"``; so each proposition becomes the label ``p0``, ``p1``, ... and the other
operators are rewritten by equivalences before printing.
"""

from __future__ import annotations

import numpy as np

from ltlrl.logic import Formula, parse
from ltlrl.logic import formula as fm
from ltlrl.logic.nnf import nnf
from ltlrl.models.plmdp import PLMDP

__all__ = ["storm_pmax", "storm_pmax_all", "to_storm_ltl", "PRECISION"]

PRECISION = 1e-10  # Storm's sound value iteration stops within this (relative) error


# ---------------------------------------------------------------------------------
# Formulas in Storm's syntax
# ---------------------------------------------------------------------------------


def to_storm_ltl(formula: str | Formula, rename: dict[str, str] | None = None) -> str:
    """``formula`` in Storm's LTL syntax, fully parenthesised, atoms renamed by ``rename``
    (default: unchanged) and quoted as Storm labels."""
    f = parse(formula) if isinstance(formula, str) else formula
    rename = rename or {}
    memo: dict[Formula, str] = {}

    def go(g: Formula) -> str:
        out = memo.get(g)
        if out is None:
            out = memo[g] = emit(g)
        return out

    def neg(g: Formula) -> str:
        return f"(!{go(g)})"

    def emit(g: Formula) -> str:
        k = g.kind
        if k == fm.TRUE:
            return "true"
        if k == fm.FALSE:
            return "false"
        if k == fm.AP:
            name = rename.get(g.name, g.name)
            return '"' + name + '"'
        if k == fm.NOT:
            return neg(g.operand)
        if k in (fm.AND, fm.OR):
            return "(" + f" {k} ".join(go(c) for c in g.children) + ")"
        if k in (fm.NEXT, fm.FINALLY, fm.GLOBALLY):
            return f"({k} {go(g.operand)})"
        a, b = g.children
        A, B = go(a), go(b)
        if k == fm.IMPLIES:  # a -> b  ==  !a | b
            return f"({neg(a)} | {B})"
        if k == fm.EQUIV:  # (a & b) | (!a & !b)
            return f"(({A} & {B}) | ({neg(a)} & {neg(b)}))"
        if k == fm.XOR:  # (a & !b) | (!a & b)
            return f"(({A} & {neg(b)}) | ({neg(a)} & {B}))"
        if k == fm.UNTIL:
            return f"({A} U {B})"
        if k == fm.RELEASE:  # a R b  ==  !(!a U !b)
            return f"(!({neg(a)} U {neg(b)}))"
        if k == fm.WEAK_UNTIL:  # a W b  ==  (a U b) | G a
            return f"(({A} U {B}) | (G {A}))"
        if k == fm.STRONG_RELEASE:  # a M b  ==  b U (a & b)
            return f"({B} U ({A} & {B}))"
        raise ValueError(f"unknown operator {k!r}")

    return go(f)


# ---------------------------------------------------------------------------------
# The (state, label) MDP
# ---------------------------------------------------------------------------------


def _pairs(model: PLMDP, extra_initial: bool):
    """Pair states: one per label entry, plus (s0, l0) when the fixed initial label is
    not among s0's entries. Returns (pair_state, pair_mask, index of (s0, l0) or None)."""
    pair_state = np.repeat(np.arange(model.num_states, dtype=np.int64), np.diff(model.label_ptr))
    pair_mask = np.asarray(model.label_set, dtype=np.int64)
    init_pair = None
    if extra_initial and model.initial_label is not None:
        lo, hi = int(model.label_ptr[model.initial]), int(model.label_ptr[model.initial + 1])
        hits = np.flatnonzero(pair_mask[lo:hi] == model.initial_label)
        if len(hits):
            init_pair = lo + int(hits[0])
        else:
            init_pair = len(pair_state)
            pair_state = np.r_[pair_state, model.initial]
            pair_mask = np.r_[pair_mask, model.initial_label]
    return pair_state, pair_mask, init_pair


def _choice_rows(model: PLMDP):
    """For each MDP choice, its row over pair states: (cols, vals) with sorted, merged
    columns (p_S(s,a,s') * p_L(s',l') for every label entry l' of every successor s')."""
    rows = []
    for c in range(model.num_choices):
        acc: dict[int, float] = {}
        nxt, prob = model.successors(c)
        for s2, p in zip(nxt.tolist(), prob.tolist()):
            lo, hi = int(model.label_ptr[s2]), int(model.label_ptr[s2 + 1])
            for k in range(lo, hi):
                v = p * float(model.label_prob[k])
                if v > 0:
                    acc[k] = acc.get(k, 0.0) + v
        cols = sorted(acc)
        rows.append((cols, [acc[k] for k in cols]))
    return rows


def _holds(f: Formula, letter: frozenset[str]) -> bool:
    """A propositional formula on one label set."""
    k = f.kind
    if k == fm.TRUE:
        return True
    if k == fm.FALSE:
        return False
    if k == fm.AP:
        return f.name in letter
    if k == fm.NOT:
        return not _holds(f.operand, letter)
    if k == fm.AND:
        return all(_holds(c, letter) for c in f.children)
    if k == fm.OR:
        return any(_holds(c, letter) for c in f.children)
    a, b = (_holds(c, letter) for c in f.children)
    if k == fm.IMPLIES:
        return not a or b
    if k == fm.EQUIV:
        return a == b
    if k == fm.XOR:
        return a != b
    raise ValueError(f"not propositional: {f}")


def build_storm_mdp(
    model: PLMDP,
    atoms: tuple[str, ...] = (),
    extra_initial: bool = True,
    monitor: tuple[Formula, ...] = (),
):
    """The (state, label) MDP as a stormpy sparse MDP, labelled ``p<i>`` for
    ``model.props[i]`` and ``q<j>`` for ``atoms[j]`` outside the model's props (which
    hold nowhere).

    With ``monitor`` = (psi_0, ..., psi_{n-1}) (propositional), every pair is further
    multiplied by a round-robin counter m: it advances from m to m+1 (mod n) when the
    current label satisfies psi_m, and the label ``done`` marks the states where it wraps
    around, so ``G F done`` holds iff every ``G F psi_i`` holds. Pair k is then the
    Storm state ``k * n`` (counter 0).

    The last Storm state is an extra absorbing state that no pair reaches.
    Returns (mdp, rename, pair_state, init_pair, stride)."""
    import stormpy  # noqa: F401  (registers the value types)
    import stormpy.datastructures as sd
    import stormpy.models as sm

    if DONE in model.props:
        raise ValueError(f"the model uses the reserved proposition {DONE!r}")
    pair_state, pair_mask, init_pair = _pairs(model, extra_initial)
    n_pairs = len(pair_state)
    stride = max(1, len(monitor))
    n = n_pairs * stride
    choice_rows = _choice_rows(model)
    letters = [model.label_names(int(m)) for m in pair_mask]
    if monitor:
        advance = np.array([[_holds(psi, lt) for psi in monitor] for lt in letters], dtype=bool)

    rows: list[int] = []
    cols: list[int] = []
    vals: list[float] = []
    groups: list[int] = []
    done: list[int] = []
    row = 0
    for k in range(n_pairs):
        for m in range(stride):
            groups.append(row)
            m2 = m
            if monitor and advance[k, m]:
                m2 = (m + 1) % stride
                if m == stride - 1:
                    done.append(k * stride + m)
            for c in model.choices(int(pair_state[k])):
                ccols, cvals = choice_rows[c]
                rows.extend([row] * len(ccols))
                cols.extend(col * stride + m2 for col in ccols)
                vals.extend(cvals)
                row += 1
    # Storm 1.x miscounts the states in LTL checks for all states when the last state
    # has no incoming transition ("Invalid item count (n) of state labeling (states:
    # n-1)"); an unlabelled absorbing state at the end, reached from nowhere, avoids it.
    groups.append(row)
    rows.append(row)
    cols.append(n)
    vals.append(1.0)
    row += 1
    n += 1
    builder = sd.SparseMatrixBuilder[float](
        rows=row,
        columns=n,
        entries=len(vals),
        force_dimensions=True,
        has_custom_row_grouping=True,
        row_groups=n,
    )
    builder.add_next_values(rows, cols, vals, groups)
    matrix = builder.build(row, n, n)

    rename = {p: f"p{i}" for i, p in enumerate(model.props)}
    for j, a in enumerate(x for x in atoms if x not in rename and x != DONE):
        rename[a] = f"q{j}"
    labelling = sm.StateLabeling(n)
    labelling.add_label("init")
    for name in rename.values():
        labelling.add_label(name)
    for i in range(len(model.props)):
        for k in np.flatnonzero(pair_mask >> i & 1).tolist():
            for m in range(stride):
                labelling.add_label_to_state(f"p{i}", k * stride + m)
    if monitor:
        rename[DONE] = "done"
        labelling.add_label("done")
        for x in done:
            labelling.add_label_to_state("done", x)
    if init_pair is not None:
        labelling.add_label_to_state("init", init_pair * stride)
    else:
        lo, hi = int(model.label_ptr[model.initial]), int(model.label_ptr[model.initial + 1])
        for k in range(lo, hi):
            labelling.add_label_to_state("init", k * stride)
    components = sm.SparseModelComponents[float](transition_matrix=matrix, state_labeling=labelling)
    return sm.SparseMdp[float](components), rename, pair_state, init_pair, stride


DONE = "<storm-oracle:done>"  # the monitor's atom (checked not to be a proposition)


def _is_propositional(f: Formula) -> bool:
    temporal = set(fm.UNARY_TEMPORAL) | set(fm.BINARY_TEMPORAL)
    return not any(g.kind in temporal for g in f.subformulas())


def _merge_gf(f: Formula) -> tuple[Formula, tuple[Formula, ...]] | None:
    """Split a top-level conjunction with at least two ``G F psi`` conjuncts (psi
    propositional) into (the rest & G F done, (psi, ...)); None if there are fewer."""
    conjuncts = f.children if f.kind == fm.AND else (f,)
    gf, rest = [], []
    for c in conjuncts:
        if (
            c.kind == fm.GLOBALLY
            and c.operand.kind == fm.FINALLY
            and _is_propositional(c.operand.operand)
        ):
            gf.append(c.operand.operand)
        else:
            rest.append(c)
    if len(gf) < 2:
        return None
    return fm.And(*rest, fm.G(fm.F(fm.ap(DONE)))), tuple(gf)


def _environment():
    import stormpy

    env = stormpy.environments.sound()
    env.solver().min_max().precision = stormpy.Rational(f"1/{round(1 / PRECISION)}")
    return env


def _check(
    model: PLMDP, g: Formula, monitor: tuple[Formula, ...], dual: bool, extra_initial: bool
) -> np.ndarray:
    """One Storm run: Pmax of ``g`` for every pair state (written as the negation of its
    dual's NNF if ``dual``; with the round-robin ``monitor`` if given)."""
    import stormpy

    mdp, rename, pair_state, _, stride = build_storm_mdp(model, g.atoms(), extra_initial, monitor)
    text = f"(!{to_storm_ltl(nnf(g, negate=True), rename)})" if dual else to_storm_ltl(g, rename)
    prop = stormpy.parse_property(f"Pmax=? [ {text} ]")
    result = stormpy.model_checking(
        mdp, prop, only_initial_states=False, environment=_environment()
    )
    return np.array(
        [result.get_value(k * stride) for k in range(len(pair_state))], dtype=np.float64
    )


def _pair_values(model: PLMDP, formula: str | Formula, extra_initial: bool):
    """Storm's Pmax for every pair state; returns (values, pair_state, init_pair)."""
    f = parse(formula) if isinstance(formula, str) else formula
    pair_state, _, init_pair = _pairs(model, extra_initial)
    if f is fm.tt or f is fm.ff:
        return np.full(len(pair_state), 1.0 if f is fm.tt else 0.0), pair_state, init_pair
    # Storm reads Spot's automaton back through HOA and rejects generalized-Rabin
    # automata with two or more Inf sets in a clause ("acc-name headers do not match",
    # e.g. for FG a & GF b & GF c). Fallbacks, in order: the same formula written as the
    # negation of its dual's NNF (Spot then often builds another automaton), and the
    # G F conjuncts merged into one through a round-robin counter in the MDP.
    attempts: list[tuple[Formula, tuple[Formula, ...], bool]] = [(f, (), False), (f, (), True)]
    merged = _merge_gf(nnf(f))
    if merged is not None:
        attempts += [(merged[0], merged[1], False), (merged[0], merged[1], True)]
    error: Exception | None = None
    for g, monitor, dual in attempts:
        try:
            return _check(model, g, monitor, dual, extra_initial), pair_state, init_pair
        except RuntimeError as e:
            if "acc-name" not in str(e):
                raise
            error = e
    raise RuntimeError(f"Storm cannot check {f}: {error}")


def storm_pmax(model: PLMDP, formula: str | Formula) -> float:
    """Pmax of ``formula`` from the model's initial state (initial label drawn from
    p_L(s0, .), or the fixed ``initial_label``), computed by Storm."""
    values, _, init_pair = _pair_values(model, formula, extra_initial=True)
    if init_pair is not None:
        return float(values[init_pair])
    lo, hi = int(model.label_ptr[model.initial]), int(model.label_ptr[model.initial + 1])
    return float(np.dot(model.label_prob[lo:hi], values[lo:hi]))


def storm_pmax_all(model: PLMDP, formula: str | Formula) -> np.ndarray:
    """For every MDP state s: sum_l p_L(s, l) * Pmax((s, l)), computed by Storm."""
    values, _, _ = _pair_values(model, formula, extra_initial=False)
    weighted = np.asarray(model.label_prob, dtype=np.float64) * values[: len(model.label_prob)]
    return np.add.reduceat(weighted, model.label_ptr[:-1]) if len(weighted) else weighted
