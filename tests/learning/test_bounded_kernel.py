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


def test_routes_take_the_likely_way_avoid_dead_labels_and_stop_where_nothing_leads():
    # States 0-4, two actions each (choice 2s + a). From 0: a0 reaches 1 surely, a1 only
    # one time in ten (else it stays). From 1: a0 reaches 2 surely, a1 reaches 2 too but
    # half of the time with label class 1, on which the automaton blocks. State 2's a1 is
    # the open target. State 3 only loops; state 4 was never entered.
    choice_ptr = np.arange(0, 11, 2)
    tab = _tables(
        11,
        [
            (0, 1, 0, 10),
            (1, 1, 0, 1),
            (1, 0, 0, 9),
            (2, 2, 0, 10),
            (3, 2, 0, 5),
            (3, 2, 1, 5),
            (4, 2, 0, 10),
            (5, 1, 0, 3),
            (6, 3, 0, 10),
            (7, 3, 0, 10),
        ],
    )
    target = np.zeros(11, dtype=np.int64)
    target[5] = 20  # (3 draws so far)
    dead = np.array([False, True])
    route = deficit_route(choice_ptr, tab, target, dead, 50)
    assert route.tolist() == [0, 0, 1, -1, -1]
    target[5] = 3  # filled: no deficit left, no route
    assert (deficit_route(choice_ptr, tab, target, dead, 50) == -1).all()


def test_the_least_filled_target_first():
    choice_ptr = np.array([0, 2])
    tab = _tables(3, [(0, 0, 0, 5), (1, 0, 0, 1)])
    target = np.array([20, 20, 0])
    assert deficit_route(choice_ptr, tab, target, np.array([False]), 5).tolist() == [1]
