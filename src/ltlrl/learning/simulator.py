"""The simulator: the only part of :mod:`ltlrl.learning` that reads a model's probabilities.

A :class:`Simulator` samples the PL-MDP: after choice c (an enabled action of the current
state) the next state s' ~ p_S(s, a, ·) and a fresh label l' ~ p_L(s', ·); an episode
starts in the model's initial state with l0 ~ p_L(s0, ·) or the model's fixed initial
label. Each choice's pair (s', l') is drawn at once from its joint distribution
p_S(s, a, s') · p_L(s', l') (the same thing as drawing s' and then l') with a Vose alias
table: one uniform draw and one table lookup per step, no data-dependent branch. The
initial label is one more row of the table.

Labels are reported as *label indices* into an alphabet that the learner chooses (the
sorted distinct label bitmasks of the model, :attr:`LearnerSpec.labels
<ltlrl.learning.spec.LearnerSpec.labels>`), so the learner never needs to decode a
bitmask in its step loop.

The learning kernel receives :attr:`Simulator.data` as one opaque tuple of arrays and
only ever hands it to :func:`sample_reset` and :func:`sample_step` (generator state as a
tuple, kept in registers); it never looks inside. :func:`sim_reset` and :func:`sim_step`
do the same on an array generator state, for other numba code and Python.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, TypeAlias

import numpy as np
from numba import njit

from ltlrl.csr import row_ranges
from ltlrl.learning.rng import State, load, seed_state, store, uniform_t
from ltlrl.models.plmdp import PLMDP

if TYPE_CHECKING:
    from ltlrl.learning.state import LearningState

#: :attr:`Simulator.data`: (packed rows, cuts, own outcomes, alias outcomes); the kernels
#: hand it on to the sampling functions unopened.
SimData: TypeAlias = tuple[np.ndarray, ...]


@njit(cache=True)
def _alias_tables(ptr: np.ndarray, prob: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vose alias tables of the distributions ``prob[ptr[i]:ptr[i+1]]``.

    Returns (cut, alias): to sample row i draw x = u · n (u uniform, n the row's size),
    j = floor(x); entry ptr[i] + j is chosen if x - j < cut[ptr[i] + j], else
    alias[ptr[i] + j] (an absolute index).
    """
    m = len(prob)
    cut = np.ones(m, dtype=np.float64)
    alias = np.arange(m).astype(np.int32)
    width = 0
    for i in range(len(ptr) - 1):
        width = max(width, ptr[i + 1] - ptr[i])
    scaled = np.empty(width, dtype=np.float64)
    small = np.empty(width, dtype=np.int64)
    large = np.empty(width, dtype=np.int64)
    for i in range(len(ptr) - 1):
        lo = ptr[i]
        n = ptr[i + 1] - lo
        if n <= 1:
            continue
        total = 0.0
        for k in range(n):
            total += prob[lo + k]
        ns = 0
        nl = 0
        for k in range(n):
            scaled[k] = prob[lo + k] * n / total
            if scaled[k] < 1.0:
                small[ns] = k
                ns += 1
            else:
                large[nl] = k
                nl += 1
        while ns > 0 and nl > 0:
            ns -= 1
            a = small[ns]
            nl -= 1
            b = large[nl]
            cut[lo + a] = scaled[a]
            alias[lo + a] = lo + b
            scaled[b] = scaled[b] + scaled[a] - 1.0
            if scaled[b] < 1.0:
                small[ns] = b
                ns += 1
            else:
                large[nl] = b
                nl += 1
        # Leftovers (rounding) keep cut = 1: they are chosen whenever their slot is.
    return cut, alias


_SHIFT = 24  # a row is packed as (first slot << _SHIFT) | size
_SIZE = (1 << _SHIFT) - 1
_LBITS = 24  # an outcome is packed as (s' << _LBITS) | label index
_LMASK = (1 << _LBITS) - 1


def _pack_rows(ptr: np.ndarray) -> np.ndarray:
    size = np.diff(ptr)
    if len(size) and size.max() > _SIZE:
        raise ValueError(f"a distribution has more than {_SIZE} outcomes")
    packed: np.ndarray = (ptr[:-1].astype(np.int64) << _SHIFT) | size
    return packed


@njit(cache=True, inline="always")
def _draw(sim: SimData, row: int, st: State) -> tuple[int, int, State]:
    """Sample row ``row`` of the joint table: (s', label index, next generator state)."""
    info, cut, own, other = sim
    packed = info[row]
    lo = packed >> _SHIFT
    n = packed & _SIZE
    u, st = uniform_t(st)
    x = u * n
    j = min(int(x), n - 1)
    i = lo + j
    a = other[i]
    b = own[i]
    out = b if x - j < cut[i] else a
    return out >> _LBITS, out & _LMASK, st


@njit(cache=True, inline="always")
def sample_step(sim: SimData, c: int, st: State) -> tuple[int, int, State]:
    """Take MDP choice ``c`` (global choice index): sample s' and a fresh label of s'.

    ``sim`` is :attr:`Simulator.data`, ``st`` a generator state in tuple form
    (:func:`ltlrl.learning.rng.load`). Returns (s', label index of l', next state);
    one uniform draw."""
    return _draw(sim, c, st)


@njit(cache=True, inline="always")
def sample_reset(sim: SimData, st: State) -> tuple[int, int, State]:
    """Start an episode: (s0, label index of l0, next state); one uniform draw."""
    return _draw(sim, len(sim[0]) - 1, st)


@njit(cache=True)
def sim_step(sim: SimData, c: int, rs: np.ndarray) -> tuple[int, int]:
    """:func:`sample_step` on an array generator state ``rs`` (advanced in place):
    (s', label index of l')."""
    s2, li, st = sample_step(sim, c, load(rs))
    store(st, rs)
    return s2, li


@njit(cache=True)
def sim_reset(sim: SimData, rs: np.ndarray) -> tuple[int, int]:
    """:func:`sample_reset` on an array generator state: (s0, label index of l0)."""
    s0, li, st = sample_reset(sim, load(rs))
    store(st, rs)
    return s0, li


class Simulator:
    """A sampler of ``model``'s transitions and labels (see the module docstring).

    ``labels``: the learner's label alphabet, sorted distinct bitmasks; every label of the
    model must be in it (default: the model's own distinct labels). Use :meth:`reset` and
    :meth:`step` from Python (e.g. an environment), :attr:`data` with
    :func:`sample_reset` / :func:`sample_step` inside numba code.
    """

    def __init__(self, model: PLMDP, labels: np.ndarray | None = None):
        if labels is None:
            labels = np.unique(model.label_set)
            if model.initial_label is not None:
                labels = np.union1d(labels, [model.initial_label])
        labels = np.asarray(labels, dtype=np.int64)
        index = np.searchsorted(labels, model.label_set)
        index = np.minimum(index, len(labels) - 1)
        if len(labels) == 0 or (labels[index] != model.label_set).any():
            raise ValueError("the label alphabet lacks some label of the model")
        if model.num_states > (1 << (63 - _LBITS)) or len(labels) > _LMASK:
            raise ValueError("too many states or labels for the simulator's packing")
        self.model = model
        self.labels = labels
        t_ptr = np.asarray(model.trans_ptr, dtype=np.int64)
        l_ptr = np.asarray(model.label_ptr, dtype=np.int64)
        nxt = np.asarray(model.trans_next, dtype=np.int64)
        # Joint rows: for every transition (c, s', p) every label (l', q) of s': p · q.
        towner, lab = row_ranges(l_ptr, nxt)
        out = (nxt[towner] << _LBITS) | index[lab]
        prob = np.asarray(model.trans_prob)[towner] * np.asarray(model.label_prob)[lab]
        per_choice = (
            np.add.reduceat(np.diff(l_ptr)[nxt], t_ptr[:-1])
            if len(nxt)
            else np.zeros(0, dtype=np.int64)
        )
        # The last row: the initial state with its initial label.
        s0 = int(model.initial)
        if model.initial_label is not None:
            i = int(np.searchsorted(labels, model.initial_label))
            if i >= len(labels) or labels[i] != model.initial_label:
                raise ValueError("the label alphabet lacks the model's initial label")
            init_out = np.array([(s0 << _LBITS) | i], dtype=np.int64)
            init_prob = np.ones(1)
        else:
            lo, hi = l_ptr[s0], l_ptr[s0 + 1]
            init_out = (np.int64(s0) << _LBITS) | index[lo:hi].astype(np.int64)
            init_prob = np.asarray(model.label_prob)[lo:hi]
        out = np.concatenate([out, init_out]).astype(np.int64)
        prob = np.ascontiguousarray(np.concatenate([prob, init_prob]), dtype=np.float64)
        ptr = np.zeros(model.num_choices + 2, dtype=np.int64)
        ptr[1:-1] = np.cumsum(per_choice)
        ptr[-1] = len(out)
        cut, alias = _alias_tables(ptr, prob)
        # Each slot holds its own outcome and its alias's outcome (no second lookup).
        self.data: SimData = (_pack_rows(ptr), cut, out, out[alias])

    @property
    def num_states(self) -> int:
        return self.model.num_states

    def reset(self, rng_state: np.ndarray) -> tuple[int, int]:
        """(s0, label index of l0); advances ``rng_state`` (see :mod:`.rng`)."""
        s, li = sim_reset(self.data, rng_state)
        return int(s), int(li)

    def step(self, choice: int, rng_state: np.ndarray) -> tuple[int, int]:
        """(s', label index of l') after global MDP choice ``choice``."""
        if not 0 <= choice < self.model.num_choices:
            raise ValueError(f"choice {choice} out of range")
        s, li = sim_step(self.data, int(choice), rng_state)
        return int(s), int(li)

    def bind(self, kernel: Callable[..., Any]) -> Callable[..., Any]:
        """The kernel a learner runs on this simulator: ``kernel`` itself (the array
        path; a Python simulator rebinds it, :mod:`.callback`)."""
        return kernel

    def attach(self, state: LearningState) -> None:
        """A learner's state: an array simulator keeps nothing in it."""

    @staticmethod
    def rng(seed: int) -> np.ndarray:
        """A generator state for :meth:`reset` / :meth:`step`."""
        return seed_state(seed)
