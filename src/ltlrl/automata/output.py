"""Automata out: one call to turn an LDGBA into text in a standard format, one to save it.

Formats: ``text`` (one block per state, for reading), ``hoa`` (HOA v1, for other
tools: Spot, Owl, Mungojerrie), ``dot`` (Graphviz). The writers live beside their
readers (:mod:`ltlrl.automata.hoa`, :mod:`ltlrl.automata.render`); this module only
dispatches, so that :mod:`ltlrl.automata.ldgba` knows nothing of formats.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

from ltlrl.atomic import write_text
from ltlrl.automata.hoa import write_hoa
from ltlrl.automata.ldgba import LDGBA
from ltlrl.automata.render import to_dot, to_text
from ltlrl.errors import LtlrlError

__all__ = ["FORMATS", "to_str", "save"]

_WRITERS: dict[str, Callable[[LDGBA], str]] = {"text": to_text, "hoa": write_hoa, "dot": to_dot}
FORMATS = tuple(_WRITERS)
_SUFFIXES = {".txt": "text", ".hoa": "hoa", ".dot": "dot", ".gv": "dot"}


def to_str(aut: LDGBA, fmt: str = "text") -> str:
    """The automaton as text in ``fmt`` (one of :data:`FORMATS`)."""
    try:
        return _WRITERS[fmt](aut)
    except KeyError:
        raise LtlrlError(f"unknown automaton format {fmt!r}: expected one of {FORMATS}") from None


def save(aut: LDGBA, path: str | os.PathLike[str], fmt: str | None = None) -> Path:
    """Write the automaton to ``path`` atomically; ``fmt`` defaults to the suffix's."""
    if fmt is None:
        fmt = _SUFFIXES.get(Path(path).suffix.lower())
        if fmt is None:
            raise LtlrlError(
                f"cannot tell the automaton format from {os.fspath(path)!r}: "
                f"give fmt, or a name ending in one of {tuple(_SUFFIXES)}"
            )
    return write_text(path, to_str(aut, fmt))
