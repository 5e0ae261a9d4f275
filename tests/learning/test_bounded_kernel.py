"""The bounded learner's kernel (:mod:`ltlrl.learning.bounded_kernel`): the routes of its
second kind of episode towards the deficit."""

import numpy as np
import pytest

from ltlrl.learning.bounded_kernel import (
    ROUTE_GAMMA,
    ROUTE_RISK,
    Outcomes,
    deficit_route,
    local_route,
    route_values,
)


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


def test_a_backup_at_the_fixed_point_changes_nothing():
    choice_ptr, tab = _five_states()
    dead = np.array([False, True])
    target = np.zeros(16, dtype=np.int64)
    target[5] = 20
    V = np.zeros(5)
    route = route_values(choice_ptr, tab, target, dead, 400, V)
    assert route.tolist() == deficit_route(choice_ptr, tab, target, dead, 400).tolist()
    assert V[3] == 0.0 and 0.0 < V[0] < V[1] < V[2] <= 1.0 + 1e-9  # 3 only loops
    W = V.copy()
    for s in range(5):
        assert local_route(s, choice_ptr, tab, target, dead, W) == route[s]
    assert np.allclose(W, V, rtol=0, atol=1e-12)


def test_where_a_target_filled_since_the_walker_turns_and_the_values_fall():
    # 0 -a0-> 1 surely, 0 -a1-> 2 half of the time (else back to 0); 1 and 2 loop; both
    # of 1's choices and 2's a0 open
    choice_ptr = np.arange(0, 7, 2)
    tab = _tables(
        10, [(0, 1, 0, 10), (1, 2, 0, 5), (1, 0, 0, 5), (2, 1, 0, 5), (3, 1, 0, 5), (4, 2, 0, 5)]
    )
    target = np.zeros(10, dtype=np.int64)
    target[[2, 3, 4]] = [6, 8, 20]
    dead = np.array([False])
    V = np.zeros(3)
    route = route_values(choice_ptr, tab, target, dead, 50, V)
    assert route[0] == 0  # to 1, surely
    target[[2, 3]] = 5  # 1's targets filled since: 0 still counts on them
    assert local_route(1, choice_ptr, tab, target, dead, V) == -1  # loops: no target
    assert V[1] == 0.0  # (not γ × its old value: a loop keeps nothing)
    assert local_route(0, choice_ptr, tab, target, dead, V) == 1  # towards 2 now
    # taken until it leaves (half of the time): γ V[2] / (2 - γ)
    assert V[0] == pytest.approx(ROUTE_GAMMA * V[2] / (2 - ROUTE_GAMMA))


def test_a_walker_goes_round_a_label_that_ends_its_walk_one_time_in_five():
    """From state 0, a0 reaches the open target through state 1, whose label the
    automaton blocks on one time in five; a1 through a safe corridor 30 steps longer.
    A walk that ends there starts again at x0, so the way round is taken. With the risk
    weighed as the discount alone (a 20 % risk worth 22 steps) walks on Table I's
    300 x 300 map ended in a blocked label after 190 steps on average, 138,000 of
    140,000 of them, and the map's far corner was not explored in 217 M samples."""
    corridor = list(range(2, 32))  # states 2-31, then the target's state 32
    S = 33
    choice_ptr = np.concatenate([[0], np.arange(2, S + 2)])  # state 0: two choices
    C = int(choice_ptr[-1])
    slots = [(0, 1, 0, 10), (1, 2, 0, 10), (2, 32, 0, 10)]
    slots += [(s + 1, s + 1, 0, 10) for s in corridor]  # s -> s + 1 (31 -> 32)
    slots += [(C + 1 + 1, 1, 0, 8), (C + 1 + 1, 1, 1, 2)]  # state 1: blocked 2 in 10
    slots += [(C + 1 + y, y, 0, 10) for y in [0, *corridor, 32]]
    tab = _tables(C + 1 + S, slots)
    target = np.zeros(C + 1 + S, dtype=np.int64)
    target[C - 1] = 20  # state 32's choice: never drawn
    route = deficit_route(choice_ptr, tab, target, np.array([False, True]), 50)
    assert route[0] == 1 and route[1] == 0 and (route[corridor] == 0).all()
    assert ROUTE_GAMMA**31 > 0.8**ROUTE_RISK * ROUTE_GAMMA**2  # (the way round is better)
    assert ROUTE_GAMMA**31 < 0.8 * ROUTE_GAMMA**2  # (and would not be at the power 1)
