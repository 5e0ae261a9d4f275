"""Stress families of the suite (:mod:`suite`, origin ``stress``): models built to hit one
cause each of issue 20's list of why learners fail, drawn from a seeded generator.

Each family is a :class:`StressFamily`: the cause it targets, the LTL tasks it cycles
through (task i of the family gets ``tasks[i % len(tasks)]``) and a maker
``make(rng, task, name) -> PLMDP``. :mod:`suite` draws the models, computes their exact
Pmax and product size and keeps a model only if Pmax > 0 and the product has at most
:data:`suite.MAX_PRODUCT_STATES` states (else it draws again).

- ``small-prob``: sparse random PL-MDPs where goals are entered only by outcomes of
  probability 0.01-0.05 and hazards lurk behind others: Pmax is a ratio of small
  probabilities, near p_min = 0.01.
- ``rare-label``: grids whose goal labels hold with probability 0.02-0.1 on entering a
  goal cell (a fresh draw each step, staying included); some goal cells also show the
  hazard with probability 0.01-0.05 (a label distribution, so never both at once).
- ``large-grid``: 15 x 15 to 30 x 30 grids with tasks over 3-4 goals (sequences,
  recurrence, reach-all), hazards on 3-8 % of the cells.
- ``many-actions``: sparse random PL-MDPs of 15-40 states with 12-20 of 20 actions per
  state.
- ``sparse-large``: sparse random PL-MDPs of 200-2000 states, 2-4 actions per state.
- ``near-tie``: two routes from the start, chains of 2-4 risky steps, whose success
  probabilities differ by 1.1-2 % (relative): a plan on point estimates picks the worse
  one often, and the worse one fails the suite's 0.99 · Pmax bar.
- ``lock``: combination locks, chains of 6-16 states with 4-10 actions, where only one
  action (a different one per state) advances and every other one resets to the start,
  with a 0.01-0.05 risk of the hazard on each reset.
- ``noisy-props``: grids whose every cell also draws 4-6 irrelevant propositions
  ``n0, n1, ...``, each with probability 0.5 (16-64 noise labels per cell, times the
  task's own label outcomes); the task reads only its 2-3 atoms.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ltlrl.logic import parse
from ltlrl.models import PLMDP
from ltlrl.models.builder import build_plmdp
from ltlrl.models.grid import grid_from_dict

Maker = Callable[[np.random.Generator, str, str], PLMDP]

NEAR_TIE_GAP = (0.011, 0.02)  # relative gap of the two routes of a near-tie task
NOISE_PROB = 0.5  # each irrelevant proposition holds with this probability
SMALL_PROB = (0.01, 0.05)  # the small probabilities of small-prob, lock and rare-label


@dataclass(frozen=True)
class StressFamily:
    """A stress family: the cause it targets, its tasks (cycled) and its model maker."""

    cause: str
    tasks: tuple[str, ...]
    make: Maker


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    return round(float(rng.uniform(lo, hi)), 3)


def _log_u(rng: np.random.Generator, lo: float, hi: float) -> float:
    return round(float(10.0 ** rng.uniform(np.log10(lo), np.log10(hi))), 3)


def label_dists(
    holds: Sequence[Mapping[str, float]], props: Sequence[str]
) -> list[dict[int, float]]:
    """Per state, the label distribution (bitmask over ``props`` -> probability) of
    propositions that hold independently with the given probabilities."""
    bit = {p: 1 << i for i, p in enumerate(props)}
    out = []
    for h in holds:
        dist = {0: 1.0}
        for atom, q in h.items():
            new: dict[int, float] = {}
            for mask, p in dist.items():
                for m, w in ((mask, p * (1.0 - q)), (mask | bit[atom], p * q)):
                    if w > 0:
                        new[m] = new.get(m, 0.0) + w
            dist = new
        out.append(dist)
    return out


def _build(
    name: str,
    task: str,
    actions: Sequence[str],
    choices: list[list[tuple[int, dict[int, float]]]],
    holds: Sequence[Mapping[str, float]],
    horizon: int,
    initial: int = 0,
) -> PLMDP:
    props = tuple(sorted(parse(task).atoms()))
    model = build_plmdp(
        [f"s{i}" for i in range(len(choices))],
        tuple(actions),
        initial,
        choices,
        props,
        label_dists(holds, props),
        task=task,
        horizon=horizon,
        name=name,
    )
    model.validate()
    return model


def _cycle(rng: np.random.Generator, n: int) -> np.ndarray:
    """A random Hamiltonian cycle: the successor of every state (all states connected)."""
    order = rng.permutation(n)
    after = np.empty(n, dtype=np.int64)
    after[order] = np.roll(order, -1)
    return after


# -- small-prob ----------------------------------------------------------------------------
def small_prob(rng: np.random.Generator, task: str, name: str) -> PLMDP:
    """20-60 states, 2-4 of 4 actions; each choice has a main successor (the first choice
    of a state follows a Hamiltonian cycle over the non-goal states) and 1-2 rare ones of
    probability 0.01-0.05 each: a goal (with probability 0.3) or any state, and a hazard
    (with probability 0.7). Goal states (2-5 % of them, at least one) are entered only by
    rare outcomes, and their last action stays surely; hazards (``u`` surely, 5-10 %) are
    main successors too. Pmax is decided by the ratios of small probabilities."""
    atoms = [a for a in sorted(parse(task).atoms()) if a != "u"]
    n = int(rng.integers(20, 61))
    states = [int(s) for s in rng.permutation(n)]
    start, rest = states[0], states[1:]
    n_goal = max(len(atoms), int(round(n * rng.uniform(0.02, 0.05))))
    goals, rest = rest[:n_goal], rest[n_goal:]
    n_haz = max(1, int(round(n * rng.uniform(0.05, 0.1))))
    hazards = rest[len(rest) - n_haz :] if "u" in parse(task).atoms() else []
    plain = [start, *rest]  # main successors never enter a goal
    order = [plain[i] for i in rng.permutation(len(plain))]
    nxt = {s: order[(j + 1) % len(order)] for j, s in enumerate(order)}
    choices: list[list[tuple[int, dict[int, float]]]] = []
    for s in range(n):
        acts = sorted(int(a) for a in rng.choice(4, size=int(rng.integers(2, 5)), replace=False))
        sc = []
        for j, a in enumerate(acts):
            main = nxt.get(s, start) if j == 0 else plain[int(rng.integers(len(plain)))]
            rare = {int(rng.choice(goals)) if rng.random() < 0.3 else int(rng.integers(n))}
            if hazards and rng.random() < 0.7:
                rare.add(int(rng.choice(hazards)))
            rare.discard(main)
            succ = {t: _u(rng, *SMALL_PROB) for t in sorted(rare)}
            succ[main] = round(1.0 - sum(succ.values()), 3)
            sc.append((a, succ))
        if s in goals:  # somewhere safe to stay
            sc[-1] = (sc[-1][0], {s: 1.0})
        choices.append(sc)
    holds: list[dict[str, float]] = [{} for _ in range(n)]
    for j, s in enumerate(goals):
        holds[s][atoms[j % len(atoms)]] = 1.0
    for s in hazards:
        holds[s]["u"] = 1.0
    return _build(name, task, ("a0", "a1", "a2", "a3"), choices, holds, 200, start)


# -- grids (rare-label, large-grid, noisy-props) ------------------------------------------
def _grid_doc(
    rng: np.random.Generator,
    task: str,
    name: str,
    rows: int,
    cols: int,
    goal_label: Callable[[str], list[Any]],
    hazard_share: tuple[float, float],
    horizon: int,
) -> dict[str, Any]:
    """A grid world dict: obstacles on up to 8 % of the cells, each goal atom on 1-2 free
    cells with the label distribution ``goal_label(atom)`` (an explicit one), hazards
    ``u`` (log-uniform in [0.01, 1]) on a share of the cells, slip 0.05-0.2."""
    atoms = sorted(parse(task).atoms())
    cells = [(r, c) for r in range(rows) for c in range(cols)]
    order = [cells[i] for i in rng.permutation(len(cells))]
    n_obs = int(rng.integers(0, rows * cols * 8 // 100 + 1))
    obstacles, free = order[:n_obs], order[n_obs:]
    start, free = free[0], free[1:]
    labels: list[dict[str, Any]] = []
    for atom in (a for a in atoms if a != "u"):
        k = int(rng.integers(1, 3))
        for cell in free[:k]:
            labels.append({"cell": list(cell), "dist": goal_label(atom)})
        free = free[k:]
    if "u" in atoms:
        n_haz = max(1, int(round(rows * cols * rng.uniform(*hazard_share))))
        for cell in free[:n_haz]:
            labels.append({"cell": list(cell), "props": {"u": _log_u(rng, 0.01, 1.0)}})
    return {
        "name": name,
        "rows": rows,
        "cols": cols,
        "start": list(start),
        "slip": _u(rng, 0.05, 0.2),
        "obstacles": [list(c) for c in obstacles],
        "label": labels,
        "horizon": horizon,
        "task": task,
    }


def rare_label(rng: np.random.Generator, task: str, name: str) -> PLMDP:
    """8 x 8 to 12 x 12 grids; a goal label holds with probability 0.02-0.1 on entering
    its cell; half the goal cells show ``u`` instead with probability 0.01-0.05."""
    rows, cols = (int(x) for x in rng.integers(8, 13, size=2))
    has_u = "u" in parse(task).atoms()

    def goal(atom: str) -> list[Any]:
        q = _u(rng, 0.02, 0.1)
        dist: list[Any] = [[[atom], q]]
        h = _u(rng, *SMALL_PROB) if has_u and rng.random() < 0.5 else 0.0
        if h:
            dist.append([["u"], h])
        dist.append([[], round(1.0 - q - h, 3)])
        return dist

    doc = _grid_doc(rng, task, name, rows, cols, goal, (0.03, 0.08), 20 * (rows + cols))
    return grid_from_dict(doc, src=name, default_name=name)


def large_grid(rng: np.random.Generator, task: str, name: str) -> PLMDP:
    """15 x 15 to 30 x 30 grids, goals with probability 0.5-1 (a third of them sure)."""
    rows, cols = (int(x) for x in rng.integers(15, 31, size=2))

    def goal(atom: str) -> list[Any]:
        q = 1.0 if rng.random() < 1 / 3 else _u(rng, 0.5, 1.0)
        return [[[atom], q], [[], round(1.0 - q, 3)]] if q < 1 else [[[atom], 1.0]]

    goals = len(set(parse(task).atoms()) - {"u"})
    doc = _grid_doc(rng, task, name, rows, cols, goal, (0.03, 0.08), 5 * goals * (rows + cols))
    return grid_from_dict(doc, src=name, default_name=name)


def noisy_props(rng: np.random.Generator, task: str, name: str) -> PLMDP:
    """Grids with 4-6 irrelevant propositions on every cell; the grid is sized so that
    the product stays near 10,000 states (5 x 5 with 64 noise labels, up to 12 x 12 with
    16), goals with probability 0.5-1."""
    k = int(rng.integers(4, 7))
    side = {4: (8, 13), 5: (6, 10), 6: (5, 8)}[k]
    rows, cols = (int(x) for x in rng.integers(*side, size=2))

    def goal(atom: str) -> list[Any]:
        q = 1.0 if rng.random() < 0.5 else _u(rng, 0.5, 1.0)
        return [[[atom], q], [[], round(1.0 - q, 3)]] if q < 1 else [[[atom], 1.0]]

    doc = _grid_doc(rng, task, name, rows, cols, goal, (0.05, 0.12), 10 * (rows + cols))
    blocked = {tuple(c) for c in doc["obstacles"]}
    free = [[r, c] for r in range(rows) for c in range(cols) if (r, c) not in blocked]
    doc["label"].append({"cells": free, "props": {f"n{i}": NOISE_PROB for i in range(k)}})
    return grid_from_dict(doc, src=name, default_name=name)


# -- random sparse (many-actions, sparse-large) --------------------------------------------
def _random_sparse(
    rng: np.random.Generator,
    task: str,
    name: str,
    states: tuple[int, int],
    actions: int,
    per_state: tuple[int, int],
    hazard_share: tuple[float, float],
) -> PLMDP:
    """Random sparse PL-MDPs: ``per_state`` of ``actions`` actions per state, 1-3
    successors each (Dirichlet probabilities, those below 0.02 lifted), the first choice
    of every state on a Hamiltonian cycle; goal atoms on 1-4 states each (probability
    0.5-1, a third sure), hazards ``u`` (log-uniform in [0.01, 1]) on ``hazard_share`` of
    them."""
    n = int(rng.integers(*states))
    after = _cycle(rng, n)
    choices: list[list[tuple[int, dict[int, float]]]] = []
    for s in range(n):
        size = int(rng.integers(*per_state))
        acts = sorted(int(a) for a in rng.choice(actions, size=size, replace=False))
        sc = []
        for j, a in enumerate(acts):
            m = int(rng.integers(1, 4))
            succ = [int(t) for t in rng.choice(n, size=m, replace=False)]
            if j == 0 and int(after[s]) not in succ:
                succ[0] = int(after[s])
            probs = np.maximum(rng.dirichlet(np.ones(m)), 0.02)
            probs = np.round(probs / probs.sum(), 3)
            top = int(np.argmax(probs))
            probs[top] = round(1.0 - (probs.sum() - probs[top]), 3)
            sc.append((a, {t: float(p) for t, p in zip(succ, probs)}))
        choices.append(sc)
    holds: list[dict[str, float]] = [{} for _ in range(n)]
    order = [int(s) for s in rng.permutation(n)]
    start, rest = order[0], order[1:]
    for atom in sorted(parse(task).atoms()):
        if atom == "u":
            for s in rest[-max(1, int(round(n * rng.uniform(*hazard_share)))) :]:
                holds[s]["u"] = _log_u(rng, 0.01, 1.0)
            continue
        for s in rng.choice(rest[: len(rest) // 2], size=int(rng.integers(1, 5)), replace=False):
            holds[int(s)][atom] = 1.0 if rng.random() < 1 / 3 else _u(rng, 0.5, 1.0)
    names = tuple(f"a{i}" for i in range(actions))
    return _build(name, task, names, choices, holds, max(100, n // 2), start)


def many_actions(rng: np.random.Generator, task: str, name: str) -> PLMDP:
    """15-40 states, 12-20 of 20 actions per state, hazards on 10-25 % of them."""
    return _random_sparse(rng, task, name, (15, 41), 20, (12, 21), (0.1, 0.25))


def sparse_large(rng: np.random.Generator, task: str, name: str) -> PLMDP:
    """200-2000 states, 2-4 of 4 actions per state, hazards on 3-8 % of them."""
    return _random_sparse(rng, task, name, (200, 2001), 4, (2, 5), (0.03, 0.08))


# -- near-tie ------------------------------------------------------------------------------
def near_tie(rng: np.random.Generator, task: str, name: str) -> PLMDP:
    """State 0 chooses ``left`` or ``right``, each surely to its route's first state; a
    route is a chain of 2-4 states whose one action ``go`` advances with probability
    0.75-0.97 and else falls into the hazard (``u``, absorbing); the last step enters the
    goal (``a``, absorbing). The two routes' success probabilities differ by 1.1-2 %
    (relative, :data:`NEAR_TIE_GAP`): redrawn until they do."""
    while True:
        lengths = [int(x) for x in rng.integers(2, 5, size=2)]
        steps = [[_u(rng, 0.75, 0.97) for _ in range(k)] for k in lengths]
        p0 = float(np.prod(steps[0]))
        gap = float(rng.uniform(*NEAR_TIE_GAP))
        target = p0 * (1.0 - gap) if rng.random() < 0.5 else p0 / (1.0 - gap)
        last = round(target / float(np.prod(steps[1][:-1])), 3)
        if not 0.5 <= last <= 0.99:
            continue
        steps[1][-1] = last
        p = [float(np.prod(s)) for s in steps]
        if NEAR_TIE_GAP[0] <= 1.0 - min(p) / max(p) <= NEAR_TIE_GAP[1]:
            break
    goal, hazard = 1, 2
    choices: list[list[tuple[int, dict[int, float]]]] = [[], [(2, {1: 1.0})], [(2, {2: 1.0})]]
    holds: list[dict[str, float]] = [{}, {"a": 1.0}, {"u": 1.0}]
    for route, probs in enumerate(steps):
        first = len(choices)
        choices[0].append((route, {first: 1.0}))
        for j, q in enumerate(probs):
            nxt = goal if j == len(probs) - 1 else len(choices) + 1
            choices.append([(2, {nxt: q, hazard: round(1.0 - q, 3)})])
            holds.append({})
    return _build(name, task, ("left", "right", "go"), choices, holds, 20)


# -- lock ----------------------------------------------------------------------------------
def lock(rng: np.random.Generator, task: str, name: str) -> PLMDP:
    """States 0..L-1 (L 6-16) of a lock with A actions (4-10): at state i the key action
    advances (with probability 0.9-1, else stays), every other action resets to state 0,
    into the hazard (``u``, absorbing) with probability 0.01-0.05. State L is the goal
    (``a``, absorbing). Pmax = 1, only by the key at every state."""
    length = int(rng.integers(6, 17))
    n_act = int(rng.integers(4, 11))
    keys = rng.integers(0, n_act, size=length)
    goal, hazard = length, length + 1
    choices: list[list[tuple[int, dict[int, float]]]] = []
    for i in range(length):
        stay = 0.0 if rng.random() < 0.5 else _u(rng, 0.01, 0.1)
        risk = _u(rng, *SMALL_PROB)
        sc = []
        for a in range(n_act):
            if a == keys[i]:
                succ = {i + 1: round(1.0 - stay, 3), i: stay}
            else:
                succ = {0: round(1.0 - risk, 3), hazard: risk}
            sc.append((a, succ))
        choices.append(sc)
    choices += [
        [(a, {goal: 1.0}) for a in range(n_act)],
        [(a, {hazard: 1.0}) for a in range(n_act)],
    ]
    holds: list[dict[str, float]] = [{} for _ in range(length)] + [{"a": 1.0}, {"u": 1.0}]
    names = tuple(f"k{a}" for a in range(n_act))
    return _build(name, task, names, choices, holds, 10 * length)


#: The stress families (the suite's origin ``stress``), in generation order.
STRESS_FAMILIES: dict[str, StressFamily] = {
    "small-prob": StressFamily(
        "small probabilities", ("G !u & F a", "G !u & G F a", "(!u U a) & F G !u"), small_prob
    ),
    "rare-label": StressFamily(
        "rare labels",
        ("F a & G !u", "G F a & G !u", "F(a & F b) & G !u", "G F a & G F b & G !u"),
        rare_label,
    ),
    "large-grid": StressFamily(
        "large grids, 3-4 goals",
        (
            "F(a & F(b & F c)) & G !u",
            "G F a & G F b & G F c & G !u",
            "F a & F b & F c & F d & G !u",
            "G F a & G F b & G F c & G F d",
        ),
        large_grid,
    ),
    "many-actions": StressFamily(
        "many actions",
        ("G !u & F a", "G F a & G F b & G !u", "F a & F b & G !u", "(!u U a) & F G !u"),
        many_actions,
    ),
    "sparse-large": StressFamily(
        "large sparse MDPs",
        ("G !u & F a", "G F a & G F b & G !u", "F a & F b & G !u", "(!u U a) & F G !u"),
        sparse_large,
    ),
    "near-tie": StressFamily("near-ties", ("F a & G !u", "G F a & G !u"), near_tie),
    "lock": StressFamily("combination locks", ("F a & G !u", "G F a & G !u"), lock),
    "noisy-props": StressFamily(
        "irrelevant noisy propositions",
        ("G !u & F a", "G F a & G F b & G !u", "(!u U a) & F G !u", "F a & F b & G !u"),
        noisy_props,
    ),
}
