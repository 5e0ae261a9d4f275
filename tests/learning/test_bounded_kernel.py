"""The bounded learner's kernel (:mod:`ltlrl.learning.bounded_kernel`): the routes of its
second kind of episode towards the deficit."""

import numpy as np

from ltlrl.learning.bounded_kernel import Outcomes, deficit_route


def _tables(num_dists: int, outcomes: list[tuple[int, int, int, int]]) -> Outcomes:
    """Outcome tables holding ``(distribution, state, label class, count)`` slots."""
    n = len(outcomes)
    head = np.full(num_dists, -1, dtype=np.int64)
    nxt = np.full(n, -1, dtype=np.int64)
    N = np.zeros(num_dists, dtype=np.int64)
    last = {}
    for i, (d, _, _, k) in enumerate(outcomes):
        if d in last:
            nxt[last[d]] = i
        else:
            head[d] = i
        last[d] = i
        N[d] += k
    col = np.array(outcomes, dtype=np.int64).T
    zeros = np.zeros(num_dists, dtype=np.int64)
    return Outcomes(
        N,
        head,
        nxt,
        col[0],
        col[1],
        col[2],
        col[3],
        col[3].copy(),
        np.array([n]),
        np.array([10]),
        zeros - 1,
        zeros.astype(np.int8),
        zeros.astype(np.int8),
        zeros,
    )


def _five_states() -> tuple[np.ndarray, Outcomes]:
    """States 0-4, two actions each (choice 2s + a; C = 10; the initial label 10; state
    y's label 11 + y). From 0: a0 reaches 1 surely, a1 one time in ten (else it stays).
    From 1: a0 reaches 2, a1 reaches 4, whose label is a blocking one half of the time.
    2's a1 has 3 draws; 3 only loops; 4 leads to 2."""
    tab = _tables(
        16,
        [
            (0, 1, 0, 10),
            (1, 1, 0, 1),
            (1, 0, 0, 9),
            (2, 2, 0, 10),
            (3, 4, 0, 10),
            (4, 2, 0, 10),
            (5, 1, 0, 3),
            (6, 3, 0, 10),
            (7, 3, 0, 10),
            (8, 2, 0, 10),
            (9, 2, 0, 10),
            (11, 0, 0, 9),
            (12, 1, 0, 21),
            (13, 2, 0, 43),
            (15, 4, 0, 5),
            (15, 4, 1, 5),
        ],
    )
    return np.arange(0, 11, 2), tab


def test_routes_take_the_likely_way_avoid_dead_labels_and_stop_where_nothing_leads():
    choice_ptr, tab = _five_states()
    dead = np.array([False, True])
    target = np.zeros(16, dtype=np.int64)
    target[5] = 20  # 2's a1 (3 draws so far)
    assert deficit_route(choice_ptr, tab, target, dead, 50).tolist() == [0, 0, 1, -1, 0]
    target[5] = 3  # filled: no deficit left, no route
    assert (deficit_route(choice_ptr, tab, target, dead, 50) == -1).all()


def test_a_state_short_of_label_draws_is_reached_by_entering_it():
    choice_ptr, tab = _five_states()
    target = np.zeros(16, dtype=np.int64)
    target[15] = 20  # 4's labels (10 draws so far)
    route = deficit_route(choice_ptr, tab, target, np.array([False, True]), 50)
    assert route.tolist() == [0, 1, 1, -1, 0]


def test_the_least_filled_target_first():
    choice_ptr = np.array([0, 2])
    tab = _tables(4, [(0, 0, 0, 5), (1, 0, 0, 1), (3, 0, 0, 6)])
    target = np.array([20, 20, 0, 0])
    assert deficit_route(choice_ptr, tab, target, np.array([False]), 5).tolist() == [1]
