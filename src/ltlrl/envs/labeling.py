"""Reading labels from a user's labelling function, with one clear error for bad ones.

A *labeler* is ``labeler(obs, info) -> iterable of proposition names``: the set of
propositions that hold in the state just observed (it may be random, as the paper's
labels are). Its vocabulary is ``propositions``: the names it may return, given by the
caller or by the labeler's own ``propositions`` attribute (the built-in toy-text labellers
carry one). :class:`LabelReader` turns its answers into bitmasks over that vocabulary
(bit i for ``propositions[i]``, as :class:`~ltlrl.models.PLMDP` labels are), and reports a
labeler that raises, returns something that is not a set of names, or names a
proposition outside its vocabulary as a :class:`LabelerError`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any

from ltlrl.errors import LtlrlError, UnknownPropositionError

Labeler = Callable[[Any, dict], Iterable[str]]


class LabelerError(LtlrlError, ValueError):
    """A labelling function failed or answered outside its vocabulary."""


def vocabulary(labeler: Labeler, propositions: Sequence[str] | None) -> tuple[str, ...]:
    """The propositions ``labeler`` may return: ``propositions``, else its own
    ``propositions`` attribute (``LabelerError`` if neither is given)."""
    props = propositions if propositions is not None else getattr(labeler, "propositions", None)
    if props is None:
        raise LabelerError(
            "give the labeler's propositions (the names it may return), "
            "e.g. propositions=('goal', 'hole')"
        )
    props = tuple(props)
    if len(set(props)) != len(props) or not all(isinstance(p, str) and p for p in props):
        raise LabelerError(f"propositions must be distinct non-empty names, got {props!r}")
    return props


class LabelReader:
    """Bitmask labels from ``labeler`` over its vocabulary (see the module docstring)."""

    def __init__(self, labeler: Labeler, propositions: Sequence[str] | None = None):
        if not callable(labeler):
            raise LabelerError(f"the labeler must be callable, got {type(labeler).__name__}")
        self.labeler = labeler
        self.props = vocabulary(labeler, propositions)
        self.index = {p: i for i, p in enumerate(self.props)}

    def check_task(self, aps: Iterable[str]) -> None:
        """Raise :class:`UnknownPropositionError` if the task names a proposition
        outside the labeler's vocabulary."""
        unknown = [a for a in aps if a not in self.index]
        if unknown:
            raise UnknownPropositionError(
                f"the task mentions {', '.join(map(repr, unknown))}, which the labeler "
                f"never returns (its propositions: {', '.join(self.props) or 'none'})"
            )

    def __call__(self, obs: Any, info: dict) -> int:
        """The label of observation ``obs`` as a bitmask."""
        try:
            names = self.labeler(obs, info)
        except Exception as e:  # the user's code: report it, with the observation
            raise LabelerError(
                f"the labeler raised {type(e).__name__}: {e} (observation {obs!r})"
            ) from e
        if isinstance(names, str) or not isinstance(names, Iterable):
            raise LabelerError(
                f"the labeler returned {names!r} for observation {obs!r}; "
                "it must return a set of proposition names"
            )
        mask = 0
        for p in names:
            i = self.index.get(p) if isinstance(p, str) else None
            if i is None:
                raise LabelerError(
                    f"the labeler returned unknown proposition {p!r} for observation "
                    f"{obs!r} (its propositions: {', '.join(self.props) or 'none'})"
                )
            mask |= 1 << i
        return mask
