"""HOA v1 input and output: Mungojerrie's automata, round trips, hand-written corner cases."""

from __future__ import annotations

import itertools
import random
import re
from pathlib import Path

import pytest

from ltlrl.automata import LDGBA, Edge, HOAError, read_hoa, save, to_str, translate, write_hoa
from ltlrl.errors import LtlrlError
from ltlrl.logic import LTLSyntaxError, holds_lasso, parse

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT.parent / "shared" / "data" / "mungojerrie" / "automata"
FILES = sorted(DATA.glob("*.hoa")) if DATA.is_dir() else []


def _subsets(aps):
    return [frozenset(c) for r in range(len(aps) + 1) for c in itertools.combinations(aps, r)]


def all_lassos(aps, max_prefix=2, max_cycle=2):
    """Every lasso with prefix length <= max_prefix and cycle length 1..max_cycle."""
    letters = _subsets(aps)
    for lp in range(max_prefix + 1):
        for prefix in itertools.product(letters, repeat=lp):
            for lc in range(1, max_cycle + 1):
                for cycle in itertools.product(letters, repeat=lc):
                    yield list(prefix), list(cycle)


def random_lassos(aps, count, seed, max_prefix=3, max_cycle=3):
    rng = random.Random(seed)
    for _ in range(count):
        lp, lc = rng.randint(0, max_prefix), rng.randint(1, max_cycle)
        word = [frozenset(a for a in aps if rng.random() < 0.5) for _ in range(lp + lc)]
        yield word[:lp], word[lp:]


def test_lasso_helpers():
    assert sum(1 for _ in all_lassos(("a",))) == (1 + 2 + 4) * (2 + 4)
    assert sum(1 for _ in all_lassos(())) == 3 * 2
    assert all(1 <= len(c) <= 3 and len(p) <= 3 for p, c in random_lassos(("a", "b"), 50, 0))


# ---------------------------------------------------------------------------------
# Mungojerrie's example automata
# ---------------------------------------------------------------------------------


def _header(text: str, key: str) -> str | None:
    m = re.search(rf"^{re.escape(key)}:[ \t]*(.*?)[ \t]*(/\*.*)?$", text, re.M)
    return m.group(1) if m else None


def _file_param(path: Path):
    return pytest.param(path, id=path.name)


@pytest.mark.parametrize("path", [_file_param(p) for p in FILES] or [None])
def test_mungojerrie_file(path):
    if path is None:
        pytest.skip(f"{DATA} is absent")
    text = path.read_text()
    acceptance = _header(text, "Acceptance")
    acc_name = _header(text, "acc-name")
    assert acceptance is not None
    if "Fin" in acceptance:
        with pytest.raises(HOAError) as err:
            read_hoa(text)
        msg = str(err.value)
        assert "unsupported acceptance condition" in msg
        assert acc_name is not None and f'"{acc_name}"' in msg
        assert err.value.line == text[: text.index("Acceptance:")].count("\n") + 1
        assert f"on line {err.value.line}" in msg
        return
    aut = read_hoa(text)
    n_states = int(_header(text, "States"))
    ap_names = re.findall(r'"((?:[^"\\]|\\.)*)"', _header(text, "AP"))
    assert int(_header(text, "AP").split()[0]) == len(ap_names)
    assert aut.num_states == n_states
    assert aut.aps == tuple(a for a in ap_names if a != "epsilon")
    assert aut.initial == int(_header(text, "Start"))
    assert aut.formula is None
    assert len(aut.names) == n_states
    declared = dict(re.findall(r'^State:\s*(\d+)\s*"([^"]*)"', text, re.M))
    for q, name in declared.items():
        assert aut.names[int(q)] == name
    assert aut.acceptance_sets == int(acceptance.split()[0])
    if acc_name == "Buchi":
        assert aut.acceptance_sets == 1


def test_mungojerrie_counts():
    if not FILES:
        pytest.skip(f"{DATA} is absent")
    read, rejected = 0, 0
    for path in FILES:
        try:
            read_hoa(path.read_text())
            read += 1
        except HOAError:
            rejected += 1
    assert read + rejected == len(FILES)
    assert read >= 20 and rejected >= 70  # 25 Büchi and 80 Fin-based files in 2024's suite


# Files whose automaton does not recognise the language of its ``name:`` formula; each
# entry is a witness lasso, the automaton's verdict on it, and why they differ.
KNOWN_MISMATCHES = {
    "binaryadd.hoa": (
        [],
        [{"maj"}, {"o"}],
        True,
        "reads (odd, maj) and checks (o, co) on alternate letters only, while the formula "
        "constrains every position",
    ),
    "binaryadd3.hoa": (
        [],
        [{"mj1", "mj2", "co1", "co2"}],
        False,
        "alternate-letter checking, and mj1 & mj2 together lead to the trap",
    ),
    "stakes.hoa": (
        [],
        [{"goal", "ruin"}],
        False,
        "ruin wins over goal on the same letter: the automaton is !ruin U (goal & !ruin)",
    ),
}


def _named_formula_files():
    out = []
    for path in FILES:
        text = path.read_text()
        if "Fin" in (_header(text, "Acceptance") or "Fin"):
            continue
        m = re.search(r'^name:\s*"((?:[^"\\]|\\.)*)"', text, re.M)
        if not m:
            continue
        try:
            phi = parse(m.group(1))
        except LTLSyntaxError:
            continue
        aut = read_hoa(text)
        if not set(phi.atoms()) <= set(aut.aps):  # names such as "NPW9" are not formulas
            continue
        out.append(pytest.param(path.name, phi, aut, id=path.name))
    return out


NAMED = _named_formula_files()


@pytest.mark.parametrize("name, phi, aut", NAMED or [pytest.param(None, None, None, id="none")])
def test_mungojerrie_language_matches_name(name, phi, aut):
    if name is None:
        pytest.skip(f"{DATA} is absent")
    if name in KNOWN_MISMATCHES:
        prefix, cycle, verdict, reason = KNOWN_MISMATCHES[name]
        assert aut.accepts_lasso(prefix, cycle) is verdict, reason
        assert holds_lasso(phi, prefix, cycle) is not verdict, reason
        return
    seed = sum(map(ord, name))
    for prefix, cycle in random_lassos(aut.aps, 50, seed):
        assert aut.accepts_lasso(prefix, cycle) == holds_lasso(phi, prefix, cycle), (
            name,
            prefix,
            cycle,
        )


def test_mungojerrie_named_files_are_found():
    if not FILES:
        pytest.skip(f"{DATA} is absent")
    names = {p.values[0] for p in NAMED}
    assert {"rrrew.hoa", "qubit.hoa", "chocolates-ws.hoa", "bfm1.hoa"} <= names
    assert set(KNOWN_MISMATCHES) <= names
    assert "bfm6.hoa" not in names  # name: "NPW9"
    assert "stakes-ra.hoa" not in names  # name is an English sentence


# ---------------------------------------------------------------------------------
# Round trips through write_hoa / read_hoa
# ---------------------------------------------------------------------------------

ROUND_TRIP = [
    "GF a & GF b",
    "FG a & G !u",
    "G(a -> F b)",
    "a U b",
    "FG(a U b)",
    "G(s -> X(!s U (b1 | b2 | b3))) & GF b1 & GF b2 & GF b3 & G !o",
    "XXa & GFb",
    "(GFa & FGb) | (FG!a & GF!b)",
    "true",
    "false",
    "a",
    'GF "x y" & FG "q\\"\\\\"',
]


def _lassos_for(aps):
    if len(aps) <= 3:
        return list(all_lassos(aps))
    # 2^|aps| letters make full enumeration too large; a fixed sample instead.
    return list(random_lassos(aps, 1500, seed=len(aps), max_prefix=2, max_cycle=2))


@pytest.mark.parametrize("text", ROUND_TRIP)
def test_round_trip(text):
    phi = parse(text)
    aut = translate(phi)
    hoa = write_hoa(aut)
    back = read_hoa(hoa)
    assert back.num_states == aut.num_states
    assert back.jump_count == aut.jump_count
    assert back.acceptance_sets == aut.acceptance_sets
    assert back.aps == aut.aps
    assert back.initial == aut.initial
    assert back.epsilon == aut.epsilon
    assert back.names == aut.names
    for q in aut.states:
        assert [(set(e.guard), e.target, e.marks) for e in back.edges[q]] == [
            (set(e.guard), e.target, e.marks) for e in aut.edges[q]
        ]
    for prefix, cycle in _lassos_for(aut.aps):
        expected = holds_lasso(phi, prefix, cycle)
        assert aut.accepts_lasso(prefix, cycle) == expected, (prefix, cycle)
        assert back.accepts_lasso(prefix, cycle) == expected, (prefix, cycle)
    assert write_hoa(back) == hoa.replace(f'name: "{_escape(str(aut.formula))}"\n', "")


def _escape(s: str) -> str:
    return s.replace("\\", "\\\\").replace('"', '\\"')


def test_round_trip_initial_component_of_translations():
    for text in ROUND_TRIP:
        aut = translate(text)
        back = read_hoa(write_hoa(aut))
        # Read Q_I = states reaching a jump or letter nondeterminism: every jumping
        # state, and never more than the translator's Q_I. The translator may keep
        # deterministic jump-free states in Q_I ("a U b"); the reader cannot tell.
        assert back.initial_component <= aut.initial_component
        assert all(q in back.initial_component for q in aut.states if aut.epsilon[q])
    assert translate("a U b").initial_component == {0}
    assert read_hoa(write_hoa(translate("a U b"))).initial_component == frozenset()


def _random_automaton(rng: random.Random) -> LDGBA:
    k = rng.randint(0, 3)
    n = rng.randint(1, 5)
    K = rng.randint(1, 3)
    aps = tuple(f"p{i}" for i in range(k))
    edges, eps = [], []
    for _ in range(n):
        row = []
        for _ in range(rng.randint(0, 3)):
            cubes = set()
            for _ in range(rng.randint(0, 2)):
                care = rng.randrange(1 << k)
                cubes.add((care, rng.randrange(1 << k) & care))
            guard = ((0, 0),) if (0, 0) in cubes else tuple(sorted(cubes))
            marks = frozenset(m for m in range(K) if rng.random() < 0.3)
            row.append(Edge(guard, rng.randrange(n), marks))
        edges.append(tuple(row))
        eps.append(tuple(rng.randrange(n) for _ in range(rng.choice([0, 0, 1, 2]))))
    return LDGBA(
        aps=aps,
        edges=tuple(edges),
        epsilon=tuple(eps),
        acceptance_sets=K,
        initial=rng.randrange(n),
        names=tuple(f'q"{i}\\' for i in range(n)),
    )


def test_round_trip_random_automata():
    rng = random.Random(7)
    for _ in range(150):
        aut = _random_automaton(rng)
        back = read_hoa(write_hoa(aut))
        assert back.aps == aut.aps and back.initial == aut.initial
        assert back.acceptance_sets == aut.acceptance_sets
        assert back.epsilon == aut.epsilon and back.names == aut.names
        for q in aut.states:
            for e, f in zip(aut.edges[q], back.edges[q], strict=True):
                assert (e.target, e.marks) == (f.target, f.marks)
                letters = range(1 << len(aut.aps))
                assert [aut_guard(e, x) for x in letters] == [aut_guard(f, x) for x in letters]
        for prefix, cycle in random_lassos(aut.aps, 20, seed=1):
            assert back.accepts_lasso(prefix, cycle) == aut.accepts_lasso(prefix, cycle)


def aut_guard(e: Edge, letter: int) -> bool:
    return any(letter & c == v for c, v in e.guard)


# ---------------------------------------------------------------------------------
# write_hoa output
# ---------------------------------------------------------------------------------


def test_write_header_and_body():
    hoa = write_hoa(translate("GF a & GF b"))
    lines = hoa.splitlines()
    assert lines[:8] == [
        "HOA: v1",
        'name: "G F a & G F b"',
        "States: 1",
        "Start: 0",
        'AP: 2 "a" "b"',
        "acc-name: generalized-Buchi 2",
        "Acceptance: 2 Inf(0)&Inf(1)",
        "properties: trans-labels explicit-labels trans-acc deterministic",
    ]
    assert lines[8] == "--BODY--" and lines[-1] == "--END--"
    assert "[0&1] 0 {0 1}" in lines


def test_write_epsilon_ap_and_jumps():
    aut = translate("FG a & G !u")
    hoa = write_hoa(aut)
    assert 'AP: 3 "a" "u" "epsilon"' in hoa
    assert "acc-name: Buchi\nAcceptance: 1 Inf(0)\n" in hoa
    assert "deterministic" not in hoa
    assert "[!1&!2] 0" in hoa  # letter edge !u gets !epsilon
    assert "[2] 1" in hoa  # the jump, no marks
    assert "[0&!1&!2] 1 {0}" in hoa


def test_write_without_jumps_has_no_epsilon_ap():
    assert "epsilon" not in write_hoa(translate("G(a -> X b)"))
    assert "AP: 0\n" in write_hoa(translate("true"))
    assert "[t] 0 {0}" in write_hoa(translate("true"))


def test_write_multi_cube_labels_and_false():
    aut = LDGBA(
        aps=("a", "b", "c"),
        edges=((Edge(((3, 3), (4, 4)), 0, frozenset({0})), Edge((), 0)),),
        epsilon=((0,),),
        acceptance_sets=1,
    )
    hoa = write_hoa(aut)
    assert "[((0&1) | 2)&!3] 0 {0}" in hoa
    assert "[f] 0" in hoa
    back = read_hoa(hoa)
    assert set(back.edges[0][0].guard) == {(3, 3), (4, 4)}
    assert back.edges[0][1].guard == ()


def test_write_nondeterministic_is_not_deterministic():
    aut = LDGBA(
        aps=("a",),
        edges=((Edge(((0, 0),), 0), Edge(((1, 1),), 0, frozenset({0}))),),
        epsilon=((),),
        acceptance_sets=1,
    )
    assert "deterministic" not in write_hoa(aut)


def test_write_rejects_epsilon_named_ap():
    aut = LDGBA(
        aps=("epsilon",),
        edges=((Edge(((0, 0),), 0, frozenset({0})),),),
        epsilon=((),),
        acceptance_sets=1,
    )
    with pytest.raises(HOAError, match="reserved"):
        write_hoa(aut)


def test_to_str_and_save(tmp_path):
    aut = translate("a U b")
    assert to_str(aut, "hoa") == write_hoa(aut)
    assert read_hoa(to_str(aut, "hoa")).num_states == aut.num_states
    assert to_str(aut, "dot").startswith("digraph")
    assert save(aut, tmp_path / "a.hoa").read_text() == write_hoa(aut)
    assert save(aut, tmp_path / "a.gv").read_text() == to_str(aut, "dot")
    with pytest.raises(LtlrlError, match="unknown automaton format 'png'"):
        to_str(aut, "png")
    with pytest.raises(LtlrlError, match="cannot tell the automaton format"):
        save(aut, tmp_path / "a.png")


# ---------------------------------------------------------------------------------
# read_hoa on hand-written texts
# ---------------------------------------------------------------------------------


def check_language(aut: LDGBA, formula: str) -> None:
    phi = parse(formula)
    for prefix, cycle in all_lassos(aut.aps):
        assert aut.accepts_lasso(prefix, cycle) == holds_lasso(phi, prefix, cycle), (prefix, cycle)


STATE_BASED = """HOA: v1
States: 2
Start: 0
AP: 1 "a"
acc-name: Buchi
Acceptance: 1 Inf(0)
properties: state-acc
--BODY--
State: 0 "wait"
[!0] 0
[0] 1
State: 1 "seen" {0}
[!0] 0
[0] 1
--END--
"""


def test_state_based_acceptance():
    aut = read_hoa(STATE_BASED)
    assert aut.names == ("wait", "seen")
    assert [e.marks for e in aut.edges[0]] == [frozenset(), frozenset()]
    assert [e.marks for e in aut.edges[1]] == [frozenset({0}), frozenset({0})]
    assert aut.initial_component == frozenset()
    check_language(aut, "GF a")


IMPLICIT = """HOA: v1
name: "GFa & GFb"
States: 1
Start: 0
AP: 2 "a" "b"
acc-name: generalized-Buchi 2
Acceptance: 2 Inf(0)&Inf(1)
--BODY--
State: 0
  0       /* [!0&!1] */
  0 {0}   /* [0&!1] */
  0 {1}   /* [!0&1] */
  0 {0 1} /* [0&1] */
--END--
"""


def test_implicit_labels():
    aut = read_hoa(IMPLICIT)
    assert aut.formula is None and aut.names == ("",)
    assert [e.guard for e in aut.edges[0]] == [((3, 0),), ((3, 1),), ((3, 2),), ((3, 3),)]
    assert [e.marks for e in aut.edges[0]] == [
        frozenset(),
        frozenset({0}),
        frozenset({1}),
        frozenset({0, 1}),
    ]
    check_language(aut, "GF a & GF b")


def test_implicit_labels_need_every_letter():
    text = IMPLICIT.replace("  0 {0 1} /* [0&1] */\n", "")
    with pytest.raises(HOAError, match="implicit labels") as err:
        read_hoa(text)
    assert err.value.line == 9


ALIASES = """HOA: v1
name: "GFa & GFb"
States: 1
Start: 0
acc-name: generalized-Buchi 2
Acceptance: 2 Inf(0)&Inf(1)
AP: 2 "a" "b"
Alias: @both @a & @b
Alias: @a 0
Alias: @b 1
--BODY--
State: 0
[!@a & !@b] 0
[@a & !@b] 0 {0}
[!@a & @b] 0 {1}
[@both] 0 {0 1}
--END--
"""


def test_aliases():
    aut = read_hoa(ALIASES)
    assert [e.guard for e in aut.edges[0]] == [((3, 0),), ((3, 1),), ((3, 2),), ((3, 3),)]
    check_language(aut, "GF a & GF b")


def test_undefined_and_cyclic_aliases():
    with pytest.raises(HOAError, match="undefined alias @c") as err:
        read_hoa(ALIASES.replace("[@both] 0", "[@c] 0"))
    assert err.value.line == 16
    with pytest.raises(HOAError, match="itself"):
        read_hoa(ALIASES.replace("Alias: @a 0", "Alias: @a !@both"))


EPSILON_TEXT = """HOA: v1
States: 2
Start: 0
AP: 2 "a" "epsilon"
acc-name: Buchi
Acceptance: 1 Inf(0)
--BODY--
State: 0 "guess"
[t] 0
[1] 1 {0}
[1 & !0] 1
State: 1 "stay a"
[0 & !1] 1 {0}
--END--
"""


def test_epsilon_edges_become_jumps():
    aut = read_hoa(EPSILON_TEXT)
    assert aut.aps == ("a",)
    assert aut.epsilon == ((1, 1), ())
    assert aut.jump_count == 2
    assert [(e.guard, e.target, e.marks) for e in aut.edges[0]] == [(((0, 0),), 0, frozenset())]
    assert [(e.guard, e.target, e.marks) for e in aut.edges[1]] == [(((1, 1),), 1, frozenset({0}))]
    assert aut.initial_component == frozenset({0})
    assert aut.is_limit_deterministic()
    check_language(aut, "FG a")


def test_epsilon_ap_not_last():
    text = (
        EPSILON_TEXT.replace('"a" "epsilon"', '"epsilon" "a"')
        .replace("[1] 1 {0}", "[0] 1 {0}")
        .replace("[1 & !0] 1", "[0 & !1] 1")
        .replace("[0 & !1] 1 {0}", "[1 & !0] 1 {0}")
    )
    aut = read_hoa(text)
    assert aut.aps == ("a",)
    assert aut.epsilon == ((1, 1), ())
    assert aut.edges[1][0].guard == ((1, 1),)
    check_language(aut, "FG a")


def test_epsilon_with_implicit_labels():
    text = """HOA: v1
States: 2
Start: 0
AP: 2 "a" "epsilon"
Acceptance: 1 Inf(0)
--BODY--
State: 0
0 1 0 1
State: 1
1 {0} 1 {0} 1 1
--END--
"""
    aut = read_hoa(text)
    assert aut.epsilon == ((0, 1), (1, 1))
    assert [e.guard for e in aut.edges[0]] == [((1, 0),), ((1, 1),)]
    assert [(e.target, e.marks) for e in aut.edges[1]] == [(1, frozenset({0}))] * 2


def test_false_label_with_epsilon_is_a_dead_letter_edge():
    aut = read_hoa(EPSILON_TEXT.replace("[t] 0", "[f] 0"))
    assert aut.edges[0][0].guard == ()
    assert aut.epsilon[0] == (1, 1)


def test_state_label_applies_to_every_edge():
    text = """HOA: v1
States: 2
Start: 1
AP: 2 "a" "b"
Acceptance: 1 Inf(0)
--BODY--
State: [0 | 1] 0 "either"
0 {0}
1
State: 1
[t] 0
--END--
"""
    aut = read_hoa(text)
    assert aut.initial == 1
    assert [set(e.guard) for e in aut.edges[0]] == [{(1, 1), (2, 2)}] * 2
    assert aut.names == ("either", "")
    assert aut.initial_component == frozenset({0, 1})  # state 0 is nondeterministic


def test_state_label_with_edge_labels_is_an_error():
    text = STATE_BASED.replace('State: 0 "wait"', 'State: [t] 0 "wait"')
    with pytest.raises(HOAError, match="state label") as err:
        read_hoa(text)
    assert err.value.line == 10


def test_headers_in_any_order_comments_and_unknown_items():
    text = """/* leading comment */ HOA: v1
tool: "hand" "1.0"
Acceptance: 1 Inf(0) /* Büchi */
AP: 1 "a\\"b"
unknown-header: 1 2 "x" foo
Start: 0
acc-name: Buchi
properties: trans-labels explicit-labels /* nested /* comment */ here */ trans-acc
name: "G F \\"a\\\\\\"b\\""
States: 1
--BODY--
State: 0 "q \\"0\\" \\\\"
[!0] 0
[0] 0 {0}
--END--
"""
    aut = read_hoa(text)
    assert aut.aps == ('a"b',)
    assert aut.names == ('q "0" \\',)
    check_language(aut, 'GF "a\\"b"')


def test_generalized_buchi_renumbering():
    text = """HOA: v1
States: 1
Start: 0
AP: 2 "a" "b"
Acceptance: 4 Inf(3) & (Inf(1) & t)
--BODY--
State: 0
[0] 0 {1 2}
[!0 & 1] 0 {3 0}
[!0 & !1] 0
--END--
"""
    aut = read_hoa(text)
    assert aut.acceptance_sets == 2
    assert [e.marks for e in aut.edges[0]] == [frozenset({0}), frozenset({1}), frozenset()]
    check_language(aut, "GF a & GF (!a & b)")


@pytest.mark.parametrize("cond", ["0 t", "1 t", "2 t"])
def test_true_acceptance_marks_every_edge(cond):
    text = f"""HOA: v1
States: 2
Start: 0
AP: 1 "a"
Acceptance: {cond}
--BODY--
State: 0
[0] 1
State: 1
[t] 1
--END--
"""
    aut = read_hoa(text)
    assert aut.acceptance_sets == 1
    assert all(e.marks == frozenset({0}) for row in aut.edges for e in row)
    check_language(aut, "a")


def test_start_missing():
    text = STATE_BASED.replace("Start: 0\n", "")
    with pytest.raises(HOAError, match="Start"):
        read_hoa(text)


def test_start_conjunctive_or_repeated():
    with pytest.raises(HOAError, match="conjunctive") as err:
        read_hoa(STATE_BASED.replace("Start: 0", "Start: 0&1"))
    assert err.value.line == 3
    with pytest.raises(HOAError, match="exactly one initial state") as err:
        read_hoa(STATE_BASED.replace("Start: 0", "Start: 0\nStart: 1"))
    assert err.value.line == 4


def test_unsupported_rabin_like_acceptance():
    text = STATE_BASED.replace("acc-name: Buchi\n", "").replace(
        "Acceptance: 1 Inf(0)", "Acceptance: 2 Fin(0) & Inf(1)"
    )
    with pytest.raises(HOAError) as err:
        read_hoa(text)
    assert str(err.value) == (
        'unsupported acceptance condition "Fin(0) & Inf(1)" on line 5: '
        "ltlrl reads Büchi and generalized Büchi only"
    )
    assert err.value.line == 5
    text = STATE_BASED.replace("acc-name: Buchi", "acc-name: Rabin 1").replace(
        "Acceptance: 1 Inf(0)", "Acceptance: 2 Fin(0) & Inf(1)"
    )
    with pytest.raises(HOAError, match=r'"Rabin 1" \(Fin\(0\) & Inf\(1\)\) on line 6'):
        read_hoa(text)


@pytest.mark.parametrize(
    "cond", ["1 f", "1 Fin(0)", "2 Inf(0) | Inf(1)", "1 Inf(!0)", "2 (Fin(0) | Inf(1)) & Inf(0)"]
)
def test_other_unsupported_conditions(cond):
    text = STATE_BASED.replace("acc-name: Buchi\n", "").replace(
        "Acceptance: 1 Inf(0)", f"Acceptance: {cond}"
    )
    with pytest.raises(HOAError, match="unsupported acceptance condition"):
        read_hoa(text)


def test_ap_index_out_of_range():
    text = STATE_BASED.replace('State: 1 "seen" {0}\n[!0] 0', 'State: 1 "seen" {0}\n[!1] 0')
    with pytest.raises(HOAError, match="AP index 1 out of range") as err:
        read_hoa(text)
    assert err.value.line == 13
    assert str(err.value).startswith("line 13: ")


def test_state_index_out_of_range():
    with pytest.raises(HOAError, match="state 2 out of range") as err:
        read_hoa(STATE_BASED.replace("[0] 1\n--END--", "[0] 2\n--END--"))
    assert err.value.line == 14
    with pytest.raises(HOAError, match="state 5 out of range") as err:
        read_hoa(STATE_BASED.replace("State: 1", "State: 5"))
    assert err.value.line == 12


def test_states_count_mismatches():
    with pytest.raises(HOAError, match="initial state 3 out of range") as err:
        read_hoa(STATE_BASED.replace("Start: 0", "Start: 3"))
    assert err.value.line == 3
    with pytest.raises(HOAError, match="defined twice") as err:
        read_hoa(STATE_BASED.replace("State: 1", "State: 0"))
    assert err.value.line == 12
    with pytest.raises(HOAError, match="announces 2"):
        read_hoa(STATE_BASED.replace('AP: 1 "a"', 'AP: 2 "a"'))


def test_undeclared_states_have_no_edges():
    # HOA lets states without a State: block exist; they have no outgoing edges.
    aut = read_hoa(STATE_BASED.replace("States: 2", "States: 3"))
    assert aut.num_states == 3 and aut.edges[2] == () and aut.names[2] == ""
    aut = read_hoa(STATE_BASED.replace("States: 2\n", ""))
    assert aut.num_states == 2


def test_missing_body_acceptance_and_end():
    with pytest.raises(HOAError, match="missing --BODY--"):
        read_hoa(STATE_BASED.split("--BODY--")[0])
    with pytest.raises(HOAError, match="missing 'Acceptance:'") as err:
        read_hoa(STATE_BASED.replace("Acceptance: 1 Inf(0)\n", ""))
    assert err.value.line == 7
    with pytest.raises(HOAError, match="missing --END--"):
        read_hoa(STATE_BASED.replace("--END--", ""))
    with pytest.raises(HOAError, match="HOA: v1"):
        read_hoa("States: 1\n" + STATE_BASED)
    with pytest.raises(HOAError, match="ABORT"):
        read_hoa(STATE_BASED.replace("--END--", "--ABORT--"))


@pytest.mark.parametrize(
    "old, new, line",
    [
        ("[0] 1\nState: 1", "[0 &] 1\nState: 1", 11),
        ("[0] 1\nState: 1", "[(0] 1\nState: 1", 11),
        ("[0] 1\nState: 1", "[0] 1 {x}\nState: 1", 11),
        ("[0] 1\nState: 1", "[0] 1 {1}\nState: 1", 11),
        ("[0] 1\nState: 1", "[0] 1&0\nState: 1", 11),
        ("[0] 1\nState: 1", "[0] 1 %\nState: 1", 11),
        ('State: 1 "seen" {0}', 'State: 1 "seen {0}', 12),
        ("Acceptance: 1 Inf(0)", "Acceptance: 1 Inf(0", 6),
        ("Acceptance: 1 Inf(0)", "Acceptance: 1 Inf(1)", 6),
        ("States: 2", "States: two", 2),
        ("HOA: v1", "HOA: v2", 1),
        ('AP: 1 "a"', 'AP: 2 "a" "a"', 4),
        ("--END--", "--END--\nHOA: v1", 16),
    ],
)
def test_syntax_errors_have_line_numbers(old, new, line):
    text = STATE_BASED.replace(old, new)
    assert text != STATE_BASED
    with pytest.raises(HOAError) as err:
        read_hoa(text)
    assert err.value.line == line
    assert f"line {line}" in str(err.value)


def test_hoa_error_is_a_value_error():
    assert issubclass(HOAError, ValueError)
    with pytest.raises(ValueError):
        read_hoa("")


def test_mutated_texts_raise_only_hoa_errors():
    """Random edits of valid texts either read or raise HOAError, nothing else."""
    rng = random.Random(11)
    sources = [
        STATE_BASED,
        IMPLICIT,
        ALIASES,
        EPSILON_TEXT,
        write_hoa(translate("(GFa & FGb) | (FG!a & GF!b)")),
    ]
    alphabet = '0123[]{}()!&|@"\\/*t f\n-:abState:Inf(Fin('
    outcomes = {"read": 0, "error": 0}
    for _ in range(1500):
        text = rng.choice(sources)
        for _ in range(rng.randint(1, 3)):
            i = rng.randrange(len(text))
            op = rng.randrange(3)
            if op == 0:
                text = text[:i] + text[i + 1 :]
            elif op == 1:
                text = text[:i] + rng.choice(alphabet) + text[i:]
            else:
                text = text[:i] + rng.choice(alphabet) + text[i + 1 :]
        try:
            assert isinstance(read_hoa(text), LDGBA)
            outcomes["read"] += 1
        except HOAError as err:
            assert err.line is None or err.line >= 1
            outcomes["error"] += 1
    assert outcomes["read"] > 100 and outcomes["error"] > 100


def test_real_epsilon_file_structure():
    """chocolates-slim.hoa (parity) with its acceptance swapped for Büchi: 211 [5] jumps."""
    path = DATA / "chocolates-slim.hoa"
    if not path.exists():
        pytest.skip(f"{path} is absent")
    text = path.read_text()
    assert "Acceptance: 2 Inf(1) | Fin(0)" in text
    text = text.replace("acc-name: parity max odd 2", "acc-name: Buchi").replace(
        "Acceptance: 2 Inf(1) | Fin(0)", "Acceptance: 2 Inf(1)"
    )
    aut = read_hoa(text)
    n_edges = len(re.findall(r"^\s*\[", text, re.M))
    assert aut.aps == ("p0", "p1", "p2", "p3", "p4")
    assert aut.num_states == 275
    assert aut.jump_count == text.count("[5]") == 211
    assert sum(len(r) for r in aut.edges) == n_edges - 211
    assert all(e.marks <= {0} for r in aut.edges for e in r)


def test_label_too_large_for_dnf():
    aps = " ".join(f'"p{i}"' for i in range(26))
    label = "&".join(f"({2 * i}|{2 * i + 1})" for i in range(13))  # 2^13 cubes
    text = (
        f"HOA: v1\nStates: 1\nStart: 0\nAP: 26 {aps}\nAcceptance: 1 Inf(0)\n--BODY--\n"
        f"State: 0\n[t] 0\n[{label}] 0 {{0}}\n--END--\n"
    )
    with pytest.raises(HOAError, match="cubes") as err:
        read_hoa(text)
    assert err.value.line == 9
    small = text.replace(label, "&".join(f"({2 * i}|{2 * i + 1})" for i in range(6)))
    assert len(read_hoa(small).edges[0][1].guard) == 64


def test_no_states():
    with pytest.raises(HOAError, match="States: 0") as err:
        read_hoa(STATE_BASED.replace("States: 2", "States: 0"))
    assert err.value.line == 2
