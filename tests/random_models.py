"""Seeded random PL-MDPs, Markov chains and LTL tasks, shared by the test folders.

Everything takes a ``numpy.random.Generator`` so that a test's cases are reproducible
from one seed. Models are small and sparse on purpose (few successors per action, some
absorbing states), so that maximum probabilities strictly between 0 and 1, several MECs
and sinks all show up often.
"""

from __future__ import annotations

import numpy as np

from ltlrl.logic import formula as fm
from ltlrl.logic.formula import Formula
from ltlrl.models.plmdp import PLMDP


def _distribution(rng: np.random.Generator, k: int) -> np.ndarray:
    """k positive probabilities summing to 1 (a few "round" values, mostly random)."""
    if k == 1:
        return np.ones(1)
    if rng.random() < 0.3:
        w = rng.integers(1, 4, size=k).astype(float)
    else:
        w = rng.random(k) + 0.05
    p = w / w.sum()
    p[-1] = 1.0 - p[:-1].sum()
    return p


def random_plmdp(
    rng: np.random.Generator,
    *,
    states: tuple[int, int] = (2, 15),
    actions: tuple[int, int] = (1, 3),
    props: tuple[str, ...] = ("a", "b", "c"),
    max_successors: int = 3,
    max_labels: int = 3,
    absorbing: float = 0.15,
) -> PLMDP:
    """A random PL-MDP: ``states`` and ``actions`` are inclusive ranges; each state
    enables a random non-empty subset of the actions, each with 1..``max_successors``
    successors; a state is made absorbing (one self-loop) with probability
    ``absorbing``; each state has 1..``max_labels`` label sets over ``props`` (a certain
    label half of the time)."""
    n = int(rng.integers(states[0], states[1] + 1))
    na = int(rng.integers(actions[0], actions[1] + 1))
    choice_ptr, choice_action, trans_ptr, trans_next, trans_prob = [0], [], [0], [], []
    for s in range(n):
        if rng.random() < absorbing:  # one self-loop
            choice_action.append(0)
            trans_next.append(s)
            trans_prob.append(1.0)
            trans_ptr.append(len(trans_next))
            choice_ptr.append(len(choice_action))
            continue
        enabled = [a for a in range(na) if rng.random() < 0.7] or [int(rng.integers(na))]
        for a in enabled:
            k = int(rng.integers(1, min(max_successors, n) + 1))
            succ = np.sort(rng.choice(n, size=k, replace=False))
            choice_action.append(a)
            trans_next.extend(succ.tolist())
            trans_prob.extend(_distribution(rng, k).tolist())
            trans_ptr.append(len(trans_next))
        choice_ptr.append(len(choice_action))
    label_ptr, label_set, label_prob = [0], [], []
    nl = 1 << len(props)
    for _ in range(n):
        k = 1 if rng.random() < 0.5 else int(rng.integers(1, min(max_labels, nl) + 1))
        masks = np.sort(rng.choice(nl, size=k, replace=False))
        label_set.extend(masks.tolist())
        label_prob.extend(_distribution(rng, k).tolist())
        label_ptr.append(len(label_set))
    model = PLMDP(
        state_names=tuple(f"s{i}" for i in range(n)),
        action_names=tuple(f"a{i}" for i in range(na)),
        initial=int(rng.integers(n)),
        choice_ptr=np.array(choice_ptr, dtype=np.int64),
        choice_action=np.array(choice_action, dtype=np.int32),
        trans_ptr=np.array(trans_ptr, dtype=np.int64),
        trans_next=np.array(trans_next, dtype=np.int32),
        trans_prob=np.array(trans_prob, dtype=np.float64),
        props=tuple(props),
        label_ptr=np.array(label_ptr, dtype=np.int64),
        label_set=np.array(label_set, dtype=np.int64),
        label_prob=np.array(label_prob, dtype=np.float64),
        name="random",
    )
    model.validate()
    return model


def random_chain(rng: np.random.Generator, **kw) -> PLMDP:
    """A random labelled Markov chain: a PL-MDP with one action per state."""
    return random_plmdp(rng, actions=(1, 1), **kw)


_UNARY = (fm.Not, fm.X, fm.F, fm.G)
_BINARY = (fm.And, fm.Or, fm.Implies, fm.Equiv, fm.Xor, fm.U, fm.R, fm.W, fm.M)


def random_formula(rng: np.random.Generator, atoms: tuple[str, ...], depth: int = 3) -> Formula:
    """A random formula over ``atoms`` using every operator, nesting depth ≤ ``depth``."""
    if depth <= 0 or rng.random() < 0.2:
        return fm.ap(str(rng.choice(atoms)))
    r = rng.random()
    if r < 0.35:
        op = _UNARY[int(rng.integers(len(_UNARY)))]
        return op(random_formula(rng, atoms, depth - 1))
    op = _BINARY[int(rng.integers(len(_BINARY)))]
    return op(random_formula(rng, atoms, depth - 1), random_formula(rng, atoms, depth - 1))


def _pattern(rng: np.random.Generator, atoms: tuple[str, ...]) -> Formula:
    """A typical task fragment: GF, FG, G!, U, response, or a small random formula."""
    a, b = (fm.ap(str(x)) for x in rng.choice(atoms, size=2))
    k = int(rng.integers(7))
    if k == 0:
        return fm.G(fm.F(a))
    if k == 1:
        return fm.F(fm.G(a))
    if k == 2:
        return fm.G(fm.Not(a))
    if k == 3:
        return fm.U(a, b)
    if k == 4:
        return fm.G(fm.Implies(a, fm.F(b)))
    if k == 5:
        return fm.F(fm.And(a, fm.X(b)))
    return random_formula(rng, atoms, 2)


def random_task(rng: np.random.Generator, atoms: tuple[str, ...] = ("a", "b", "c")) -> Formula:
    """A random task: a small random formula, or a conjunction/disjunction of 1-3 typical
    fragments (GF/FG/U mixtures), sometimes negated."""
    if rng.random() < 0.3:
        f = random_formula(rng, atoms, 3)
    else:
        parts = [_pattern(rng, atoms) for _ in range(int(rng.integers(1, 4)))]
        f = fm.And(*parts) if rng.random() < 0.7 else fm.Or(*parts)
    if rng.random() < 0.15:
        f = fm.Not(f)
    return f
