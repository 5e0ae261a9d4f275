"""Grid worlds from TOML: motion model, labels, map, refinement, obstacles, errors."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

from ltlrl.models import ModelError, load_grid_toml
from tests.models.helpers import label_dist, reference_motion, same_dist, successors

E = frozenset()


def fs(*props: str) -> frozenset[str]:
    return frozenset(props)


def toml(text: str) -> str:
    return textwrap.dedent(text).strip() + "\n"


def check_motion(m, obstacles, slip):
    g = m.grid
    for s in range(m.num_states):
        r, c = int(g.cell_row[s]), int(g.cell_col[s])
        assert m.state_names[s] == f"r{r}c{c}"
        assert m.enabled_actions(s) == ["N", "S", "E", "W", "R"]
        for a in "NSEWR":
            ref = reference_motion(g.rows, g.cols, obstacles, slip, r, c, a)
            assert same_dist(successors(m, m.state_names[s], a), ref), (r, c, a)


# --- motion -----------------------------------------------------------------------------


@pytest.mark.parametrize("slip", [0.0, 0.1, 0.3, 1.0])
def test_motion_model_with_obstacles(slip):
    m = load_grid_toml(
        toml(f"""
        rows = 4
        cols = 5
        start = [0, 0]
        slip = {slip}
        obstacles = [[1, 1], [2, 3], [0, 4]]
    """)
    )
    assert m.num_states == 17
    assert m.grid.obstacles == ((0, 4), (1, 1), (2, 3))
    assert "r1c1" not in m.state_names
    check_motion(m, {(1, 1), (2, 3), (0, 4)}, slip)
    m.validate()


def test_moves_into_obstacles_stay_put():
    m = load_grid_toml(
        toml("""
        rows = 3
        cols = 3
        start = [0, 0]
        slip = 0.2
        obstacles = [[1, 1]]
    """)
    )
    assert same_dist(successors(m, "r0c1", "S"), {"r0c1": 0.8, "r0c0": 0.1, "r0c2": 0.1})
    assert same_dist(successors(m, "r1c0", "E"), {"r1c0": 0.8, "r0c0": 0.1, "r2c0": 0.1})
    assert same_dist(successors(m, "r0c0", "N"), {"r0c0": 0.9, "r0c1": 0.1})


def test_deterministic_grid_has_one_successor_per_choice():
    m = load_grid_toml("rows = 2\ncols = 2\nstart = [0, 0]\n")
    assert np.array_equal(np.diff(m.trans_ptr), np.ones(20))
    assert successors(m, "r0c0", "E") == {"r0c1": 1.0}
    assert successors(m, "r0c0", "N") == {"r0c0": 1.0}
    assert m.props == ()
    assert all(label_dist(m, n) == {E: 1.0} for n in m.state_names)


def test_successors_sorted_and_arrays_typed():
    m = load_grid_toml("rows = 3\ncols = 3\nstart = [1, 1]\nslip = 0.5\n")
    for c in range(m.num_choices):
        nxt, _ = m.successors(c)
        assert list(nxt) == sorted(set(nxt.tolist()))
    assert m.choice_ptr.dtype == np.int64 and m.trans_ptr.dtype == np.int64
    assert m.choice_action.dtype == np.int32 and m.trans_next.dtype == np.int32
    assert m.label_set.dtype == np.int64 and m.trans_prob.dtype == np.float64
    assert m.grid.cell_row.dtype == np.int32
    assert m.state_names[m.initial] == "r1c1"


# --- labels -----------------------------------------------------------------------------


def test_independent_props_combine():
    m = load_grid_toml(
        toml("""
        rows = 1
        cols = 3
        start = [0, 0]
        [[label]]
        cell = [0, 1]
        props = { Obs = 0.1, Sply = 0.5 }
        [[label]]
        cells = [[0, 2]]
        dist = [[["a", "b"], 0.3], [["a"], 0.7]]
    """)
    )
    assert m.props == ("Obs", "Sply", "a", "b")
    assert same_dist(
        label_dist(m, "r0c1"), {fs("Obs", "Sply"): 0.05, fs("Obs"): 0.05, fs("Sply"): 0.45, E: 0.45}
    )
    assert same_dist(label_dist(m, "r0c2"), {fs("a", "b"): 0.3, fs("a"): 0.7})
    assert label_dist(m, "r0c0") == {E: 1.0}


def test_map_and_label_tables_combine_independently():
    m = load_grid_toml(
        toml("""
        start = [0, 0]
        map = \"\"\"
        . O
        B .
        \"\"\"
        [legend]
        O = { Obs = 0.9 }
        B = { Base = 1 }
        [[label]]
        cells = [[0, 1], [1, 1]]
        dist = [[["Sply"], 0.25], [[], 0.75]]
    """)
    )
    assert (m.grid.rows, m.grid.cols) == (2, 2)
    assert same_dist(
        label_dist(m, "r0c1"),
        {fs("Obs", "Sply"): 0.225, fs("Obs"): 0.675, fs("Sply"): 0.025, E: 0.075},
    )
    assert same_dist(label_dist(m, "r1c1"), {fs("Sply"): 0.25, E: 0.75})
    assert label_dist(m, "r1c0") == {fs("Base"): 1.0}


def test_certain_and_impossible_props():
    m = load_grid_toml(
        toml("""
        rows = 1
        cols = 2
        start = [0, 0]
        [[label]]
        cell = [0, 1]
        props = { a = 1, b = 0 }
    """)
    )
    assert m.props == ("a", "b")  # b is mentioned, so it is a proposition of the model
    assert label_dist(m, "r0c1") == {fs("a"): 1.0}


def test_explicit_distribution_merges_repeated_sets_and_drops_zeros():
    m = load_grid_toml(
        toml("""
        rows = 1
        cols = 1
        start = [0, 0]
        [[label]]
        cell = [0, 0]
        dist = [[["a"], 0.25], [["a"], 0.25], [["b"], 0], [[], 0.5]]
    """)
    )
    assert label_dist(m, "r0c0") == {fs("a"): 0.5, E: 0.5}
    assert m.props == ("a", "b")


def test_map_layout_variants_are_equal():
    spaced = load_grid_toml(
        toml("""
        start = [0, 0]
        map = \"\"\"
        . a #

        b . .
        \"\"\"
        legend = { a = { p = 0.5 }, b = { q = 1 } }
    """)
    )
    compact = load_grid_toml(
        'start = [0, 0]\nmap = ".a#\\nb.."\nlegend = { a = { p = 0.5 }, b = { q = 1 } }\n'
    )
    for key in (
        "choice_ptr",
        "choice_action",
        "trans_ptr",
        "trans_next",
        "trans_prob",
        "label_ptr",
        "label_set",
        "label_prob",
    ):
        assert np.array_equal(getattr(spaced, key), getattr(compact, key)), key
    assert spaced.state_names == compact.state_names == ("r0c0", "r0c1", "r1c0", "r1c1", "r1c2")
    assert spaced.grid.obstacles == ((0, 2),)


def test_metadata():
    m = load_grid_toml(
        toml("""
        name = "tiny"
        description = "a tiny grid"
        task = "G F a"
        horizon = 42
        rows = 1
        cols = 2
        start = [0, 1]
    """)
    )
    assert (m.name, m.task, m.horizon) == ("tiny", "G F a", 42)
    assert m.state_names[m.initial] == "r0c1"


def test_name_defaults_to_file_stem(tmp_path):
    p = tmp_path / "my_grid.toml"
    p.write_text("rows = 1\ncols = 1\nstart = [0, 0]\n")
    assert load_grid_toml(p).name == "my_grid"
    assert load_grid_toml(str(p)).name == "my_grid"


# --- refinement -------------------------------------------------------------------------

REFINE_BASE = """
    start = [1, 2]
    slip = 0.1
    map = \"\"\"
    a . . # .
    . . b . .
    . . . . c
    \"\"\"
    [legend]
    a = { A = 1 }
    b = { B = 0.3 }
    c = [[["C", "D"], 0.6], [["C"], 0.4]]
"""


def test_refine_3_carries_everything_over():
    coarse = load_grid_toml(toml(REFINE_BASE))
    fine = load_grid_toml(toml("refine = 3\n" + REFINE_BASE))
    assert coarse.num_states == 14
    assert fine.num_states == 14 * 9
    assert (fine.grid.rows, fine.grid.cols) == (9, 15)
    assert fine.props == coarse.props == ("A", "B", "C", "D")
    assert set(fine.grid.obstacles) == {(r, c) for r in range(3) for c in range(9, 12)}
    assert fine.state_names[fine.initial] == "r3c6"  # top-left sub-cell of (1, 2)
    for s in range(fine.num_states):
        r, c = int(fine.grid.cell_row[s]), int(fine.grid.cell_col[s])
        assert label_dist(fine, f"r{r}c{c}") == label_dist(coarse, f"r{r // 3}c{c // 3}")
    check_motion(fine, set(fine.grid.obstacles), 0.1)


@pytest.mark.parametrize(
    "corner, start",
    [
        ("top-left", "r3c6"),
        ("top-right", "r3c8"),
        ("bottom-left", "r5c6"),
        ("bottom-right", "r5c8"),
    ],
)
def test_refine_start_corner(corner, start):
    m = load_grid_toml(toml(f'refine = 3\nstart_corner = "{corner}"\n' + REFINE_BASE))
    assert m.state_names[m.initial] == start


def test_refine_keyword_overrides_file():
    m = load_grid_toml(toml("refine = 3\n" + REFINE_BASE), refine=2)
    assert m.num_states == 14 * 4
    assert load_grid_toml(toml(REFINE_BASE), refine=1).num_states == 14


def test_refine_fifteen_by_fifteen():
    m = load_grid_toml("rows = 5\ncols = 5\nstart = [4, 0]\nslip = 0.1\nrefine = 3\n")
    assert m.num_states == 225
    assert m.state_names[m.initial] == "r12c0"


def test_refine_200_by_200():
    m = load_grid_toml(
        toml("""
        rows = 5
        cols = 5
        start = [4, 0]
        slip = 0.1
        refine = 40
        [[label]]
        cell = [1, 3]
        props = { Obs = 0.9 }
        [[label]]
        cell = [0, 4]
        props = { Base = 1 }
    """)
    )
    assert m.num_states == 40000
    assert m.num_choices == 200000
    assert (m.grid.rows, m.grid.cols) == (200, 200)
    m.validate()
    assert same_dist(
        successors(m, "r100c100", "N"), {"r99c100": 0.9, "r100c99": 0.05, "r100c101": 0.05}
    )
    assert same_dist(successors(m, "r199c0", "S"), {"r199c0": 0.95, "r199c1": 0.05})
    assert same_dist(label_dist(m, "r79c159"), {fs("Obs"): 0.9, E: 0.1})
    assert label_dist(m, "r80c159") == {E: 1.0}
    assert label_dist(m, "r0c199") == {fs("Base"): 1.0}
    assert m.state_names[m.initial] == "r160c0"


def test_refine_with_obstacles_200_by_200():
    m = load_grid_toml(
        "rows = 5\ncols = 5\nstart = [0, 0]\nslip = 0.1\nrefine = 40\nobstacles = [[2, 2]]\n"
    )
    assert m.num_states == 40000 - 1600
    assert len(m.grid.obstacles) == 1600
    assert "r80c80" not in m.state_names
    assert same_dist(successors(m, "r79c80", "S"), {"r79c80": 0.9, "r79c79": 0.05, "r79c81": 0.05})


# --- errors -----------------------------------------------------------------------------

OK = "rows = 3\ncols = 4\nstart = [0, 0]\n"
MAP_OK = 'start = [0, 0]\nmap = """\n. O\n. .\n"""\n'

BAD_TOML = [
    ("rows = 3\ncols = = 4\n", r"^<string>: invalid TOML: .*\(at line 2, column 8\)$"),
    ("rows = 3\ncols = [1,\n", r"^<string>: invalid TOML: .*\(at end of document\)$"),
    (
        MAP_OK + "[legend]\nO = {a = 1}\nslip = 0.1\n",
        r"legend: key 'slip' must be a single character; 'slip' is a top-level key: put it "
        r"before the first table, not after \[legend\]",
    ),
    (
        OK + "[[label]]\ncell = [0, 0]\nprops = {a = 1}\nhorizon = 3\n",
        r"label\[0\]: unknown key 'horizon' .*; 'horizon' is a top-level key",
    ),
    (OK + "slipp = 0.1\n", r"<string>: unknown key 'slipp' \(known keys: name, "),
    ("cols = 4\nstart = [0, 0]\n", r"<string>: missing key 'rows'$"),
    ("rows = 3\nstart = [0, 0]\n", r"<string>: missing key 'cols'$"),
    ("rows = 3\ncols = 4\n", r"<string>: missing key 'start'$"),
    ("rows = 0\ncols = 4\nstart = [0, 0]\n", r"rows: expected a positive integer, got 0"),
    ('rows = "3"\ncols = 4\nstart = [0, 0]\n', r"rows: expected a positive integer, got '3'"),
    ("rows = true\ncols = 4\nstart = [0, 0]\n", r"rows: expected a positive integer, got True"),
    (
        "rows = 3\ncols = 4\nstart = [3, 0]\n",
        r"<string>: start: cell \[3, 0\] outside the 3 x 4 grid \(rows 0..2, cols 0..3\)",
    ),
    ("rows = 3\ncols = 4\nstart = [0, -1]\n", r"start: cell \[0, -1\] outside the 3 x 4 grid"),
    ("rows = 3\ncols = 4\nstart = [0]\n", r"start: expected a cell \[row, col\], got \[0\]"),
    ("rows = 3\ncols = 4\nstart = [0.5, 1]\n", r"start: expected a cell \[row, col\]"),
    (OK + "obstacles = [[0, 0]]\n", r"<string>: start: cell \[0, 0\] is an obstacle"),
    ('start = [0, 1]\nmap = ". #"\n', r"start: cell \[0, 1\] is an obstacle"),
    (OK + "obstacles = [[1, 1], [3, 1]]\n", r"obstacles\[1\]: cell \[3, 1\] outside the 3 x 4"),
    (OK + "obstacles = [1, 1]\n", r"obstacles\[0\]: expected a cell \[row, col\], got 1"),
    (OK + "obstacles = 3\n", r"obstacles: expected a list of cells"),
    (OK + "slip = 1.5\n", r"<string>: slip: probability 1.5 outside \[0, 1\]"),
    (OK + "slip = -0.1\n", r"slip: probability -0.1 outside \[0, 1\]"),
    (OK + 'slip = "x"\n', r"slip: probability must be a number, got 'x'"),
    (OK + "slip = nan\n", r"slip: probability must be a number, got nan"),
    (OK + "refine = 0\n", r"refine: expected a positive integer, got 0"),
    (
        OK + 'start_corner = "middle"\n',
        r"start_corner: expected one of top-left, top-right, bottom-left, bottom-right, "
        r"got 'middle'",
    ),
    (OK + "horizon = 0\n", r"horizon: expected a positive integer, got 0"),
    (OK + "task = 5\n", r"task: expected an LTL formula as a string"),
    (OK + "name = 5\n", r"name: expected a string"),
    (OK + "description = 5\n", r"description: expected a string"),
    (
        "rows = 3\n" + MAP_OK + "[legend]\nO = {a = 1}\n",
        r"map: the map is 2 x 2 but rows = 3, cols = 2",
    ),
    ('start = [0, 0]\nmap = """\n. .\n. . .\n"""\n', r"map: row 1 has 3 cells, row 0 has 2"),
    ('start = [0, 0]\nmap = """\n\n  \n"""\n', r"map: the map is empty"),
    ("start = [0, 0]\nmap = 5\n", r"map: expected a multi-line string"),
    (MAP_OK, r"<string>: map: row 0, col 1: character 'O' is not in \[legend\]"),
    (MAP_OK + "[legend]\nOO = {a = 1}\n", r"legend: key 'OO' must be a single character"),
    (MAP_OK + '[legend]\nO = {a = 1}\n"#" = {b = 1}\n', r"legend: '#' is reserved"),
    (MAP_OK + '[legend]\nO = {a = 1}\n"." = {b = 1}\n', r"legend: '\.' is reserved"),
    (MAP_OK + "legend = 3\n", r"legend: expected a table mapping map characters"),
    (OK + "[legend]\nO = {a = 1}\n", r"legend: given without a map"),
    (MAP_OK + "[legend]\nO = 5\n", r"legend\.O: expected a table \{prop = probability, "),
    (
        MAP_OK + "[legend]\nO = {Obs = 1.2}\n",
        r"<string>: legend\.O\.Obs: probability 1.2 outside \[0, 1\]",
    ),
    (MAP_OK + "[legend]\nO = {Obs = true}\n", r"legend\.O\.Obs: probability must be a number"),
    (
        MAP_OK + '[legend]\nO = [[["a"], 0.5]]\n',
        r"legend\.O: label probabilities sum to 0.5, not 1",
    ),
    (MAP_OK + "[legend]\nO = []\n", r"legend\.O: empty label distribution"),
    (MAP_OK + '[legend]\nO = [["a", 1]]\n', r"legend\.O\[0\]: expected \[\[prop, \.\.\.\], "),
    (
        MAP_OK + "[legend]\nO = [[[1], 1]]\n",
        r"legend\.O\[0\]: proposition names must be non-empty strings, got 1",
    ),
    (
        OK + "[[label]]\ncell = [0, 0]\nprops = {a = 1}\ncolor = 3\n",
        r"<string>: label\[0\]: unknown key 'color' \(known keys: cell, cells, props, dist\)",
    ),
    (OK + "[[label]]\nprops = {a = 1}\n", r"label\[0\]: give exactly one of 'cell' and 'cells'"),
    (
        OK + "[[label]]\ncell = [0, 0]\ncells = [[0, 1]]\nprops = {a = 1}\n",
        r"label\[0\]: give exactly one of 'cell' and 'cells'",
    ),
    (OK + "[[label]]\ncell = [0, 0]\n", r"label\[0\]: give exactly one of 'props' and 'dist'"),
    (
        OK + '[[label]]\ncell = [0, 0]\nprops = {a = 1}\ndist = [[["a"], 1]]\n',
        r"label\[0\]: give exactly one of 'props' and 'dist'",
    ),
    (
        OK + "[[label]]\ncell = [0, 0]\nprops = {a = 1}\n[[label]]\ncell = [5, 0]\n"
        "props = {b = 1}\n",
        r"label\[1\]\.cell: cell \[5, 0\] outside the 3 x 4 grid",
    ),
    (
        OK + "[[label]]\ncells = [[0, 0], [0, 4]]\nprops = {a = 1}\n",
        r"label\[0\]\.cells\[1\]: cell \[0, 4\] outside the 3 x 4 grid",
    ),
    (
        OK + "[[label]]\ncells = []\nprops = {a = 1}\n",
        r"label\[0\]\.cells: expected a non-empty list of cells",
    ),
    (
        OK + "obstacles = [[1, 1]]\n[[label]]\ncell = [1, 1]\nprops = {a = 1}\n",
        r"label\[0\]: cell \[1, 1\] is an obstacle",
    ),
    (
        OK + '[[label]]\ncell = [0, 0]\ndist = [[["a"], 0.3], [[], 0.6]]\n',
        r"label\[0\]\.dist: label probabilities sum to 0.9, not 1",
    ),
    (OK + "[[label]]\ncell = [0, 0]\ndist = []\n", r"label\[0\]\.dist: empty label distribution"),
    (
        OK + "[[label]]\ncell = [0, 0]\ndist = {a = 1}\n",
        r"label\[0\]\.dist: expected a list of \[\[prop, \.\.\.\], probability\]",
    ),
    (
        OK + '[[label]]\ncell = [0, 0]\nprops = [[["a"], 1]]\n',
        r"label\[0\]\.props: expected a table \{prop = probability\}",
    ),
    (
        OK + "[[label]]\ncell = [0, 0]\nprops = {a = -1}\n",
        r"label\[0\]\.props\.a: probability -1 outside \[0, 1\]",
    ),
    (OK + "label = 3\n", r"label: expected an array of tables \[\[label\]\]"),
    (
        MAP_OK + "[legend]\nO = {Obs = 0.5}\n[[label]]\ncell = [0, 1]\nprops = {Obs = 0.2}\n",
        r"<string>: cell \[0, 1\]: proposition 'Obs' is given twice \(legend\.O and "
        r"label\[0\]\.props\)",
    ),
    (
        OK + "[[label]]\ncells = [[2, 3], [2, 3]]\nprops = {a = 0.5}\n",
        r"cell \[2, 3\]: proposition 'a' is given twice "
        r"\(label\[0\]\.props and label\[0\]\.props\)",
    ),
    (
        OK + "[[label]]\ncell = [0, 0]\nprops = {a = 0.5}\n[[label]]\ncell = [0, 0]\n"
        'dist = [[["a", "b"], 1]]\n',
        r"cell \[0, 0\]: proposition 'a' is given twice",
    ),
]


@pytest.mark.parametrize("text, message", BAD_TOML)
def test_malformed_toml(text, message):
    with pytest.raises(ModelError, match=message):
        load_grid_toml(text)


def test_refine_keyword_must_be_positive():
    with pytest.raises(ModelError, match=r"refine: expected a positive integer, got 0"):
        load_grid_toml(OK, refine=0)


def test_error_names_the_file(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text(OK + "slip = 2\n")
    with pytest.raises(ModelError, match=rf"^{p}: slip: probability 2 outside \[0, 1\]$"):
        load_grid_toml(p)


def test_missing_file():
    with pytest.raises(ModelError, match=r"^no such model file: nowhere/grid\.toml$"):
        load_grid_toml("nowhere/grid.toml")
