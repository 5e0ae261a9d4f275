"""Small hand-built PL-MDPs for the analysis tests (arrays built directly)."""

from __future__ import annotations

import numpy as np

from ltlrl.models import build_grid
from ltlrl.models.plmdp import PLMDP


def plmdp(states, actions, initial, transitions, labels, props, initial_label=None) -> PLMDP:
    """A PL-MDP from lists: ``transitions[s]`` = [(action index, {s': p}), ...] in choice
    order, ``labels[s]`` = {label bitmask: p}."""
    choice_ptr, choice_action, trans_ptr, trans_next, trans_prob = [0], [], [0], [], []
    for row in transitions:
        for a, succ in row:
            choice_action.append(a)
            for t in sorted(succ):
                trans_next.append(t)
                trans_prob.append(succ[t])
            trans_ptr.append(len(trans_next))
        choice_ptr.append(len(choice_action))
    label_ptr, label_set, label_prob = [0], [], []
    for dist in labels:
        for mask in sorted(dist):
            label_set.append(mask)
            label_prob.append(dist[mask])
        label_ptr.append(len(label_set))
    m = PLMDP(
        state_names=tuple(states),
        action_names=tuple(actions),
        initial=initial,
        choice_ptr=np.array(choice_ptr, dtype=np.int64),
        choice_action=np.array(choice_action, dtype=np.int32),
        trans_ptr=np.array(trans_ptr, dtype=np.int64),
        trans_next=np.array(trans_next, dtype=np.int32),
        trans_prob=np.array(trans_prob, dtype=np.float64),
        props=tuple(props),
        label_ptr=np.array(label_ptr, dtype=np.int64),
        label_set=np.array(label_set, dtype=np.int64),
        label_prob=np.array(label_prob, dtype=np.float64),
        initial_label=initial_label,
    )
    m.validate()
    return m


def example1() -> PLMDP:
    """The paper's Example 1 (Fig. 1): s0 {r0}, s1 {r1}, s2 {r2}; deterministic actions
    a01, a02 at s0, a10, a11 at s1, a20, a22 at s2 (a_ij goes from s_i to s_j)."""
    return plmdp(
        ["s0", "s1", "s2"],
        ["a01", "a02", "a10", "a11", "a20", "a22"],
        0,
        [
            [(0, {1: 1.0}), (1, {2: 1.0})],
            [(2, {0: 1.0}), (3, {1: 1.0})],
            [(4, {0: 1.0}), (5, {2: 1.0})],
        ],
        [{0b001: 1.0}, {0b010: 1.0}, {0b100: 1.0}],
        ["r0", "r1", "r2"],
    )


EXAMPLE1_TASK = "G F r1 & G F r2"


def case1() -> PLMDP:
    """The paper's case 1 grid (PAPER.md): 5 x 4, start (0,0), slip 0.1, t and u certain."""
    cls = np.zeros((5, 4), dtype=np.int64)
    for r, c in [(1, 3), (3, 0), (3, 2)]:
        cls[r, c] = 1
    for r, c in [(0, 2), (2, 2), (4, 1), (4, 3)]:
        cls[r, c] = 2
    return build_grid(
        5,
        4,
        (0, 0),
        slip=0.1,
        label_class=cls,
        class_dists=[{0: 1.0}, {0b01: 1.0}, {0b10: 1.0}],
        props=("t", "u"),
    )


CASE1_TASK = "F G t & G !u"
CASE1_PMAX = [[1, 1, 0, 1], [1, 1, 0.9, 1], [1, 1, 0, 1], [1, 1, 1, 1], [1, 0, 0.9, 0]]


def case2(refine: int = 1) -> PLMDP:
    """The paper's case 2 map (5 x 5, start (4,0), slip 0.1, probabilistic Obs), each cell
    split into refine x refine cells (refine = 20 gives a 100 x 100 grid)."""
    cls = np.zeros((5, 5), dtype=np.int64)
    cls[4, 4], cls[0, 4], cls[0, 0] = 1, 2, 3
    cls[1, 3], cls[2, 0], cls[4, 3] = 4, 5, 6
    obs = 0b1000
    dists = [
        {0: 1.0},
        {0b0001: 1.0},
        {0b0010: 1.0},
        {0b0100: 1.0},
        {obs: 0.9, 0: 0.1},
        {obs: 0.2, 0: 0.8},
        {obs: 0.1, 0: 0.9},
    ]
    return build_grid(
        5,
        5,
        (4, 0),
        slip=0.1,
        label_class=cls,
        class_dists=dists,
        props=("Base1", "Base2", "Base3", "Obs"),
        refine=refine,
    )


CASE2_TASK = "G F Base1 & G F Base2 & G F Base3 & G !Obs"


def risky_or_safe(p_risky: float = 0.8, p_leave: float = 0.01) -> PLMDP:
    """Task ``G F g``. From s0 (no label): ``risky`` reaches the accepting loop R {g} at
    once with probability p_risky, else a dead end D; ``safe`` enters a waiting room W
    that it leaves with probability p_leave per step for the accepting loop G2 {g}.
    Pmax = 1 (be safe); a short-sighted discount prefers the quick risky loop."""
    g = 0b1
    return plmdp(
        ["s0", "R", "D", "W", "G2"],
        ["risky", "safe", "stay"],
        0,
        [
            [(0, {1: p_risky, 2: 1 - p_risky}), (1, {3: 1.0})],
            [(2, {1: 1.0})],
            [(2, {2: 1.0})],
            [(2, {3: 1 - p_leave, 4: p_leave})],
            [(2, {4: 1.0})],
        ],
        [{0: 1.0}, {g: 1.0}, {0: 1.0}, {0: 1.0}, {g: 1.0}],
        ["g"],
    )


def lottery_chain() -> PLMDP:
    """A Markov chain for ``G F a & G !b``: s0 {} moves to s1 {} and then to the absorbing
    A {a} with 0.3, to B {b} (then absorbing; reading b kills the task) with 0.2, and to
    the absorbing C {} with 0.5. Exact probability 0.3."""
    a, b = 0b01, 0b10
    return plmdp(
        ["s0", "s1", "A", "B", "C"],
        ["go"],
        0,
        [
            [(0, {1: 1.0})],
            [(0, {2: 0.3, 3: 0.2, 4: 0.5})],
            [(0, {2: 1.0})],
            [(0, {3: 1.0})],
            [(0, {4: 1.0})],
        ],
        [{0: 1.0}, {0: 1.0}, {a: 1.0}, {b: 1.0}, {0: 1.0}],
        ["a", "b"],
    )
