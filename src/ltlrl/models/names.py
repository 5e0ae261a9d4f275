"""State names made on first use.

A model read from Storm (PRISM, DRN) has up to millions of states whose names only a
display needs (a policy listing, an error message, a run directory). :class:`LazyNames`
is a read-only sequence of strings that behaves like the tuple of names (length,
indexing, iteration, ``index``, equality with a tuple, ``repr``, pickling) but calls its
``make`` function only when a name is first asked for; its length never needs them.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from typing import Any, overload


class LazyNames(Sequence[str]):
    """``count`` names, made by ``make()`` (a sequence of exactly ``count`` strings) on
    first use and kept."""

    __slots__ = ("_count", "_make", "_names")

    def __init__(self, count: int, make: Callable[[], Sequence[str]]):
        self._count = int(count)
        self._make: Callable[[], Sequence[str]] | None = make
        self._names: tuple[str, ...] | None = None

    @property
    def made(self) -> bool:
        """Whether the names have been made (for tests of laziness)."""
        return self._names is not None

    def names(self) -> tuple[str, ...]:
        """All names as a tuple (made now if not yet)."""
        if self._names is None:
            assert self._make is not None
            names = tuple(self._make())
            if len(names) != self._count:
                raise RuntimeError(f"expected {self._count} state names, got {len(names)}")
            self._names, self._make = names, None
        return self._names

    def __len__(self) -> int:
        return self._count

    @overload
    def __getitem__(self, i: int) -> str: ...
    @overload
    def __getitem__(self, i: slice) -> tuple[str, ...]: ...
    def __getitem__(self, i: Any) -> Any:
        return self.names()[i]

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __contains__(self, name: object) -> bool:
        return name in self.names()

    def index(self, name: Any, start: int = 0, stop: int | None = None) -> int:
        return self.names().index(name, start, self._count if stop is None else stop)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, LazyNames):
            return self.names() == other.names()
        if isinstance(other, tuple):
            return self.names() == other
        return NotImplemented

    def __hash__(self) -> int:
        return hash(self.names())

    def __repr__(self) -> str:
        return repr(self.names())

    def __reduce__(self) -> tuple[Any, ...]:
        return (tuple, (self.names(),))


def numbered(count: int, prefix: str = "s") -> LazyNames:
    """``s0, s1, ...``: the names of states known only by their number."""
    return LazyNames(count, lambda: [f"{prefix}{i}" for i in range(count)])
