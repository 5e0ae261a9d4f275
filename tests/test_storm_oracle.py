"""The Storm Pmax oracle (tests/storm_oracle.py) on hand-built PL-MDPs with known answers,
on lasso words against the independent lasso semantics, and on Mungojerrie PRISM models
against Storm's own check of the PRISM file and the published values."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stormpy")

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from ltlrl.logic import holds_lasso, parse  # noqa: E402
from ltlrl.logic.nnf import nnf  # noqa: E402
from ltlrl.models.plmdp import PLMDP  # noqa: E402
from tests import storm_oracle  # noqa: E402
from tests.storm_oracle import storm_pmax, storm_pmax_all, to_storm_ltl  # noqa: E402
from tests.strategies import ALL_ATOMS, ATOMS, formulas, lassos  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
MUNGOJERRIE = ROOT.parent / "shared" / "data" / "mungojerrie"


def plmdp(choices, labels, props, initial=0, initial_label=None, names=None) -> PLMDP:
    """``choices[s]`` = [(action, [(next, p), ...]), ...];
    ``labels[s]`` = [(set of props, p), ...]."""
    actions: list[str] = []
    cp, ca, tp, tn, tpr = [0], [], [0], [], []
    for row in choices:
        for a, succ in row:
            if a not in actions:
                actions.append(a)
            ca.append(actions.index(a))
            for n, p in succ:
                tn.append(n)
                tpr.append(p)
            tp.append(len(tn))
        cp.append(len(ca))
    lp, ls, lpr = [0], [], []
    for row in labels:
        for props_set, p in row:
            ls.append(sum(1 << props.index(x) for x in props_set))
            lpr.append(p)
        lp.append(len(ls))
    model = PLMDP(
        state_names=tuple(names or (f"s{i}" for i in range(len(choices)))),
        action_names=tuple(actions),
        initial=initial,
        choice_ptr=np.array(cp, dtype=np.int64),
        choice_action=np.array(ca, dtype=np.int32),
        trans_ptr=np.array(tp, dtype=np.int64),
        trans_next=np.array(tn, dtype=np.int32),
        trans_prob=np.array(tpr, dtype=np.float64),
        props=tuple(props),
        label_ptr=np.array(lp, dtype=np.int64),
        label_set=np.array(ls, dtype=np.int64),
        label_prob=np.array(lpr, dtype=np.float64),
        initial_label=initial_label,
    )
    model.validate()
    return model


def loop(s):
    return [("stay", [(s, 1.0)])]


# ---------------------------------------------------------------------------------
# Hand-built models
# ---------------------------------------------------------------------------------


def test_chain_reach_half():
    # s0 --a--> s1 {b} or s2 {} with 1/2 each; both absorbing.
    m = plmdp(
        [[("a", [(1, 0.5), (2, 0.5)])], loop(1), loop(2)],
        [[(set(), 1.0)], [({"b"}, 1.0)], [(set(), 1.0)]],
        ["b"],
    )
    assert storm_pmax(m, "F b") == pytest.approx(0.5, abs=1e-9)
    assert storm_pmax(m, "X b") == pytest.approx(0.5, abs=1e-9)
    assert storm_pmax(m, "b") == pytest.approx(0.0, abs=1e-9)
    assert storm_pmax(m, "G !b") == pytest.approx(0.5, abs=1e-9)
    assert storm_pmax(m, "F G b") == pytest.approx(0.5, abs=1e-9)
    np.testing.assert_allclose(storm_pmax_all(m, "F b"), [0.5, 1.0, 0.0], atol=1e-9)


def test_label_at_time_zero_and_next_label():
    # s0 is {a} w.p. 0.3, s1 is {a} w.p. 0.8; s0 -> s1 -> s1 ...
    m = plmdp(
        [[("go", [(1, 1.0)])], loop(1)],
        [[({"a"}, 0.3), (set(), 0.7)], [({"a"}, 0.8), (set(), 0.2)]],
        ["a"],
    )
    assert storm_pmax(m, "a") == pytest.approx(0.3, abs=1e-9)  # the label of s0
    assert storm_pmax(m, "X a") == pytest.approx(0.8, abs=1e-9)  # the label of s1
    assert storm_pmax(m, "a & X a") == pytest.approx(0.24, abs=1e-9)  # independent draws
    assert storm_pmax(m, "X X a") == pytest.approx(0.8, abs=1e-9)  # fresh draw on loop
    assert storm_pmax(m, "G a") == pytest.approx(0.0, abs=1e-9)
    assert storm_pmax(m, "G F a & G F !a") == pytest.approx(1.0, abs=1e-9)
    np.testing.assert_allclose(storm_pmax_all(m, "a"), [0.3, 0.8], atol=1e-9)


def test_fixed_initial_label():
    labels = [[({"a"}, 0.3), (set(), 0.7)], [({"a"}, 0.8), (set(), 0.2)]]
    choices = [[("go", [(1, 1.0)])], loop(1)]
    with_a = plmdp(choices, labels, ["a", "b"], initial_label=0b01)
    without = plmdp(choices, labels, ["a", "b"], initial_label=0)
    assert storm_pmax(with_a, "a") == pytest.approx(1.0, abs=1e-9)
    assert storm_pmax(without, "a") == pytest.approx(0.0, abs=1e-9)
    assert storm_pmax(with_a, "a & X a") == pytest.approx(0.8, abs=1e-9)
    # A fixed label outside p_L(s0, .) still counts for time 0 only.
    only_b = plmdp(choices, labels, ["a", "b"], initial_label=0b10)
    assert storm_pmax(only_b, "b & X !b") == pytest.approx(1.0, abs=1e-9)
    assert storm_pmax(only_b, "F G b") == pytest.approx(0.0, abs=1e-9)
    # storm_pmax_all ignores the fixed label: it averages over p_L(s, .).
    np.testing.assert_allclose(storm_pmax_all(only_b, "a"), [0.3, 0.8], atol=1e-9)


def test_scheduler_sees_label_before_acting():
    # s0 is {a} or {} with 1/2 each; "l" leads to s1 {g}, "r" to s2 {}. The scheduler
    # sees the label drawn at s0 before it picks, so it can go left exactly when a holds.
    m = plmdp(
        [[("l", [(1, 1.0)]), ("r", [(2, 1.0)])], loop(1), loop(2)],
        [[({"a"}, 0.5), (set(), 0.5)], [({"g"}, 1.0)], [(set(), 1.0)]],
        ["a", "g"],
    )
    # Only a label-observing scheduler gets 1 for "a <-> X g" (a blind one gets 1/2).
    assert storm_pmax(m, "a <-> X g") == pytest.approx(1.0, abs=1e-9)
    assert storm_pmax(m, "a ^ X g") == pytest.approx(1.0, abs=1e-9)
    assert storm_pmax(m, "a & X g") == pytest.approx(0.5, abs=1e-9)


def test_safe_and_risky_actions():
    # s0: "safe" stays; "risky" reaches bad w.p. 0.5; "try" reaches goal w.p. 0.9 and
    # otherwise stays. s3: only "gamble", goal w.p. 0.9, bad w.p. 0.1.
    m = plmdp(
        [
            [("safe", [(0, 1.0)]), ("risky", [(2, 0.5), (0, 0.5)]), ("try", [(1, 0.9), (0, 0.1)])],
            loop(1),
            loop(2),
            [("gamble", [(1, 0.9), (2, 0.1)])],
        ],
        [[(set(), 1.0)], [({"goal"}, 1.0)], [({"bad"}, 1.0)], [(set(), 1.0)]],
        ["goal", "bad"],
    )
    assert storm_pmax(m, "G !bad") == pytest.approx(1.0, abs=1e-9)
    assert storm_pmax(m, "F goal") == pytest.approx(1.0, abs=1e-9)
    assert storm_pmax(m, "!bad U goal") == pytest.approx(1.0, abs=1e-9)
    assert storm_pmax(m, "F bad") == pytest.approx(1.0, abs=1e-9)
    assert storm_pmax(m, "X bad") == pytest.approx(0.5, abs=1e-9)
    np.testing.assert_allclose(
        storm_pmax_all(m, "F goal & G !bad"), [1.0, 1.0, 0.0, 0.9], atol=1e-9
    )


def test_generalized_buchi_on_a_loop():
    # s0 {a} -> s1 {} -> s2 {b} -> s0, deterministic.
    m = plmdp(
        [[("n", [(1, 1.0)])], [("n", [(2, 1.0)])], [("n", [(0, 1.0)])]],
        [[({"a"}, 1.0)], [(set(), 1.0)], [({"b"}, 1.0)]],
        ["a", "b", "c"],
    )
    assert storm_pmax(m, "G F a & G F b") == pytest.approx(1.0, abs=1e-9)
    assert storm_pmax(m, "F G a") == pytest.approx(0.0, abs=1e-9)
    assert storm_pmax(m, "G F a & G F b & F G !c") == pytest.approx(1.0, abs=1e-9)
    assert storm_pmax(m, "G F a & G F b & F G !a") == pytest.approx(0.0, abs=1e-9)


def fin_and_two_inf_model() -> PLMDP:
    # From s0: "x" to loop s1{a} <-> s2{b,c}; "y" to loop s3{a} <-> s4{};
    # "z" w.p. 0.4 to loop s5{a} <-> s6{b}, else to s3.
    def to(t):
        return [("n", [(t, 1.0)])]

    return plmdp(
        [
            [("x", [(1, 1.0)]), ("y", [(3, 1.0)]), ("z", [(5, 0.4), (3, 0.6)])],
            to(2),
            to(1),
            to(4),
            to(3),
            to(6),
            to(5),
        ],
        [
            [(set(), 1.0)],
            [({"a"}, 1.0)],
            [({"b", "c"}, 1.0)],
            [({"a"}, 1.0)],
            [(set(), 1.0)],
            [({"a"}, 1.0)],
            [({"b"}, 1.0)],
        ],
        ["a", "b", "c"],
    )


def test_fin_with_two_inf_sets():
    """FG !c & GF a & GF b: Storm rejects Spot's generalized-Rabin automaton for the
    plain formula; the oracle falls back to equivalent encodings."""
    m = fin_and_two_inf_model()
    assert storm_pmax(m, "F G !c & G F a & G F b") == pytest.approx(0.4, abs=1e-9)
    np.testing.assert_allclose(
        storm_pmax_all(m, "G F a & G F b & F G !c"), [0.4, 0, 0, 0, 0, 1, 1], atol=1e-9
    )
    assert storm_pmax(m, "G F a & G F b") == pytest.approx(1.0, abs=1e-9)


def test_round_robin_monitor_agrees_with_direct_check():
    m = fin_and_two_inf_model()
    f = parse("G F a & G F b & G !(a & c)")
    merged, monitor = storm_oracle._merge_gf(nnf(f))
    assert len(monitor) == 2
    direct = storm_oracle._check(m, f, (), dual=False, extra_initial=True)
    via_monitor = storm_oracle._check(m, merged, monitor, dual=False, extra_initial=True)
    dual = storm_oracle._check(m, f, (), dual=True, extra_initial=True)
    np.testing.assert_allclose(direct, via_monitor, atol=1e-9)
    np.testing.assert_allclose(direct, dual, atol=1e-9)


def test_atoms_the_model_never_labels_are_false():
    m = plmdp([loop(0)], [[({"a"}, 1.0)]], ["a"])
    assert storm_pmax(m, "F zzz") == 0.0
    assert storm_pmax(m, "G !zzz & a") == pytest.approx(1.0, abs=1e-9)
    assert storm_pmax(m, "true") == 1.0
    assert storm_pmax(m, "false") == 0.0


def test_storm_syntax_uses_only_supported_operators():
    text = to_storm_ltl(parse("(a R b) -> (c W (d M e)) ^ (x <-> y)"))
    assert " R " not in text and " W " not in text and " M " not in text
    assert "->" not in text and "<->" not in text and "^" not in text
    assert to_storm_ltl(parse("G F a"), {"a": "p0"}) == '(G (F "p0"))'


# ---------------------------------------------------------------------------------
# Lasso words: Pmax is 1 iff the word satisfies the formula
# ---------------------------------------------------------------------------------


def lasso_model(prefix, cycle, props) -> PLMDP:
    word = list(prefix) + list(cycle)
    n = len(word)
    nxt = list(range(1, n)) + [len(prefix)]
    return plmdp(
        [[("n", [(nxt[i], 1.0)])] for i in range(n)], [[(set(w), 1.0)] for w in word], list(props)
    )


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(f=formulas(ATOMS, max_depth=3), word=lassos(ATOMS))
def test_lasso_words_agree_with_lasso_semantics(f, word):
    prefix, cycle = word
    expected = 1.0 if holds_lasso(f, prefix, cycle) else 0.0
    assert storm_pmax(lasso_model(prefix, cycle, ATOMS), f) == pytest.approx(expected, abs=1e-9)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(f=formulas(ALL_ATOMS, max_depth=2), data=st.data())
def test_odd_atom_names(f, data):
    prefix, cycle = data.draw(lassos(ALL_ATOMS, max_prefix=2, max_cycle=2))
    expected = 1.0 if holds_lasso(f, prefix, cycle) else 0.0
    model = lasso_model(prefix, cycle, ALL_ATOMS)
    assert storm_pmax(model, f) == pytest.approx(expected, abs=1e-9)


# ---------------------------------------------------------------------------------
# Mungojerrie PRISM models: oracle = Storm on the PRISM file = published pmax
# ---------------------------------------------------------------------------------

ROWS = [
    ("models/craps.prism", "automata/craps.hoa"),
    ("models/frozenSmall.prism", "automata/frozen.hoa"),
    ("models/headstails.prism", "automata/HHbeforeTH.hoa"),
    ("models/mdp4.prism", "automata/mdp4safe.hoa"),
    ("models/efronR.prism", "automata/unfair.hoa"),
    ("models/knuthYao.prism", "automata/knuthYao.hoa"),
    ("models/markov1.prism", "automata/markov1.hoa"),
    ("models/ishift.prism", "automata/ishift-small.hoa"),
    ("models/morris.prism", "automata/morris.hoa"),
    ("models/binaryadd.prism", "automata/binaryadd.hoa"),
]


def benchmark_rows():
    path = MUNGOJERRIE / "benchmarks.csv"
    if not path.is_file():
        return {}
    with path.open(newline="") as f:
        return {(r["model"], r["automaton"]): r for r in csv.DictReader(f)}


def storm_direct(prism_path: Path, formula) -> float:
    """Storm's own Pmax=? [phi] on the PRISM program, labels by their PRISM names."""
    import stormpy

    program = stormpy.parse_prism_program(str(prism_path))
    prop = stormpy.parse_properties(f"Pmax=? [ {to_storm_ltl(formula)} ]", program)[0]
    model = stormpy.build_model(program, [prop])
    result = stormpy.model_checking(
        model, prop, only_initial_states=True, environment=storm_oracle._environment()
    )
    return result.get_value(model.initial_states[0])


@pytest.mark.parametrize("key", ROWS, ids=[Path(m).stem + "/" + Path(a).stem for m, a in ROWS])
def test_mungojerrie_rows(key):
    rows = benchmark_rows()
    if key not in rows:
        pytest.skip("shared Mungojerrie data not available")
    from ltlrl.models.prism import load_prism

    row = rows[key]
    formula = parse(row["property"])
    path = MUNGOJERRIE / row["model"]
    model = load_prism(path)
    assert set(formula.atoms()) <= set(model.props)
    oracle = storm_pmax(model, formula)
    assert oracle == pytest.approx(storm_direct(path, formula), abs=1e-8)
    assert oracle == pytest.approx(float(row["pmax"]), abs=1e-4)


def test_mungojerrie_all_states_agree_with_storm():
    """Per-state values (storm_pmax_all) equal Storm's on the PRISM model, state by state
    (load_prism keeps Storm's state order)."""
    path = MUNGOJERRIE / "models" / "frozenSmall.prism"
    if not path.is_file():
        pytest.skip("shared Mungojerrie data not available")
    import stormpy

    from ltlrl.models.prism import load_prism

    formula = parse("!trap U goal")
    model = load_prism(path)
    program = stormpy.parse_prism_program(str(path))
    prop = stormpy.parse_properties(f"Pmax=? [ {to_storm_ltl(formula)} ]", program)[0]
    built = stormpy.build_model(program, [prop])
    result = stormpy.model_checking(built, prop, environment=storm_oracle._environment())
    direct = [result.get_value(s) for s in range(built.nr_states)]
    np.testing.assert_allclose(storm_pmax_all(model, formula), direct, atol=1e-8)


def test_mungojerrie_fin_and_two_inf():
    """shoot1 with (FG !z02) & (GF z00) & (GF z03): the case Storm's HOA reader rejects
    as written; the oracle's fallback reproduces the published value."""
    rows = benchmark_rows()
    key = ("models/shoot1.prism", "automata/robots8.hoa")
    if key not in rows:
        pytest.skip("shared Mungojerrie data not available")
    from ltlrl.models.prism import load_prism

    model = load_prism(MUNGOJERRIE / key[0])
    assert storm_pmax(model, rows[key]["property"]) == pytest.approx(
        float(rows[key]["pmax"]), abs=1e-4
    )
