"""The probabilistic-labelled MDP (PL-MDP) value: plain numpy arrays.

States 0..S-1. The enabled actions of state s are its *choices*, rows
``choice_ptr[s]:choice_ptr[s+1]``; choice c is action ``choice_action[c]`` (an index
into ``action_names``) and moves to ``trans_next[trans_ptr[c]:trans_ptr[c+1]]`` with
probabilities ``trans_prob[...]``. Every time a transition enters s (self-loops
included) a fresh label is drawn from s's label distribution, rows
``label_ptr[s]:label_ptr[s+1]`` of ``label_set`` (bitmasks over ``props``: bit i set
iff ``props[i]`` holds) and ``label_prob``. The initial label is drawn from the
initial state's distribution unless ``initial_label`` fixes it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class GridInfo:
    """How a grid world's states lie on the map: cell (row, col) of each state,
    row 0 at the top."""

    rows: int
    cols: int
    cell_row: np.ndarray  # int32 per state
    cell_col: np.ndarray  # int32 per state
    obstacles: tuple[tuple[int, int], ...] = ()


@dataclass(frozen=True, eq=False)
class PLMDP:
    state_names: Sequence[str]  # a tuple, or LazyNames (made on first use)
    action_names: tuple[str, ...]
    initial: int
    choice_ptr: np.ndarray  # int64, S+1
    choice_action: np.ndarray  # int32, C
    trans_ptr: np.ndarray  # int64, C+1
    trans_next: np.ndarray  # int32, T
    trans_prob: np.ndarray  # float64, T
    props: tuple[str, ...]
    label_ptr: np.ndarray  # int64, S+1
    label_set: np.ndarray  # int64, total label entries (bitmask over props)
    label_prob: np.ndarray  # float64
    initial_label: int | None = None  # a bitmask, or None: drawn from p_L(initial)
    task: str | None = None  # the LTL task recorded in the model file
    horizon: int | None = None  # the episode length τ recorded in the model file
    name: str = ""
    grid: GridInfo | None = field(default=None, repr=False)

    @property
    def num_states(self) -> int:
        return len(self.state_names)

    @property
    def num_choices(self) -> int:
        return len(self.choice_action)

    def choices(self, s: int) -> range:
        return range(int(self.choice_ptr[s]), int(self.choice_ptr[s + 1]))

    def enabled_actions(self, s: int) -> list[str]:
        return [self.action_names[self.choice_action[c]] for c in self.choices(s)]

    def successors(self, c: int) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = self.trans_ptr[c], self.trans_ptr[c + 1]
        return self.trans_next[lo:hi], self.trans_prob[lo:hi]

    def labels(self, s: int) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = self.label_ptr[s], self.label_ptr[s + 1]
        return self.label_set[lo:hi], self.label_prob[lo:hi]

    def label_names(self, mask: int) -> frozenset[str]:
        return frozenset(p for i, p in enumerate(self.props) if mask >> i & 1)

    def validate(self) -> None:
        """Raise ModelError if the arrays are inconsistent (shapes, ranges, sums)."""
        from ltlrl.models.errors import ModelError

        S = self.num_states
        if S == 0:
            raise ModelError("the model has no states")
        if not 0 <= self.initial < S:
            raise ModelError("initial state out of range")
        if len(self.choice_ptr) != S + 1 or len(self.label_ptr) != S + 1:
            raise ModelError("choice_ptr and label_ptr need one entry per state plus one")
        if len(self.trans_ptr) != self.num_choices + 1:
            raise ModelError("trans_ptr needs one entry per choice plus one")
        if len(self.trans_next) and (self.trans_next.min() < 0 or self.trans_next.max() >= S):
            raise ModelError("a transition leads to an unknown state")
        no_action = np.flatnonzero(np.diff(self.choice_ptr) == 0)
        if len(no_action):
            raise ModelError(f"state {self.state_names[int(no_action[0])]!r} has no enabled action")
        lengths = np.diff(self.trans_ptr)
        sums = _row_sums(self.trans_prob, self.trans_ptr, lengths)
        bad = np.flatnonzero((lengths == 0) | (np.abs(sums - 1.0) > 1e-9))
        if len(bad):
            c = int(bad[0])
            s = int(np.searchsorted(self.choice_ptr, c, side="right") - 1)
            raise ModelError(
                f"state {self.state_names[s]!r}, action "
                f"{self.action_names[self.choice_action[c]]!r}: probabilities sum to "
                f"{float(sums[c]):.12g}, not 1"
            )
        llengths = np.diff(self.label_ptr)
        lsums = _row_sums(self.label_prob, self.label_ptr, llengths)
        empty = np.flatnonzero(llengths == 0)
        if len(empty):
            raise ModelError(
                f"state {self.state_names[int(empty[0])]!r} has an empty label distribution"
            )
        bad = np.flatnonzero(np.abs(lsums - 1.0) > 1e-9)
        if len(bad):
            s = int(bad[0])
            raise ModelError(
                f"state {self.state_names[s]!r}: label probabilities sum to "
                f"{float(lsums[s]):.12g}, not 1"
            )
        if (self.trans_prob < 0).any() or (self.trans_prob > 1).any():
            raise ModelError("a transition probability lies outside [0, 1]")
        if (self.label_prob < 0).any() or (self.label_prob > 1).any():
            raise ModelError("a label probability lies outside [0, 1]")


def _row_sums(values: np.ndarray, ptr: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Sum of each CSR row (0 for an empty row), without a per-entry temporary."""
    sums = np.zeros(len(lengths))
    full = lengths > 0
    if len(values):
        sums[full] = np.add.reduceat(values, ptr[:-1][full])
    return sums
