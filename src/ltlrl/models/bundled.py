"""The bundled examples (the paper's models), shipped inside the package.

They live in ``ltlrl/examples/`` (package data, read through :mod:`importlib.resources`;
in a source checkout that folder is the repository's ``examples/``), so they work after
a plain ``pip install`` from any directory. Each is known by its file's stem:
``case1`` is ``case1.toml``, ``example1`` is ``example1.json``; every verb that takes a
model (``ltlrl learn case1``) and :func:`ltlrl.load_model` accept that name.
"""

from __future__ import annotations

import atexit
import contextlib
from importlib import resources
from pathlib import Path

MODEL_SUFFIXES = (".json", ".toml")
#: Bundled model files that are not loaded by name (they need stormpy and constants).
OTHER_SUFFIXES = (".prism",)
_files = contextlib.ExitStack()
atexit.register(_files.close)


def _folder():
    return resources.files("ltlrl") / "examples"


def names() -> list[str]:
    """The bundled models' names, sorted."""
    folder = _folder()
    if not folder.is_dir():
        return []
    return sorted(
        Path(e.name).stem for e in folder.iterdir() if Path(e.name).suffix in MODEL_SUFFIXES
    )


def other_files() -> list[str]:
    """The bundled model files with :data:`OTHER_SUFFIXES` (``walk.prism``), sorted: they
    are used by their file, with ``--const`` (``ltlrl examples`` lists them)."""
    folder = _folder()
    if not folder.is_dir():
        return []
    return sorted(e.name for e in folder.iterdir() if Path(e.name).suffix in OTHER_SUFFIXES)


def usage(filename: str) -> str | None:
    """The example command a bundled file's first lines give (`ltlrl ...` in
    backquotes), if any."""
    import re

    head = path(filename).read_text(errors="replace")[:2000]
    found = re.search(r"`(ltlrl [^`]+)`", head)
    return found.group(1) if found else None


def path(filename: str) -> Path:
    """A bundled file (``"case1.toml"``, ``"case1.ltl"``) as a path on disk
    (FileNotFoundError if there is none)."""
    entry = _folder() / filename
    if not entry.is_file():
        raise FileNotFoundError(f"no bundled example {filename}")
    if isinstance(entry, Path):
        return entry
    return _files.enter_context(resources.as_file(entry))  # e.g. inside a zip


def model_path(name: str) -> Path | None:
    """The model file of the bundled example ``name``, or None if there is none."""
    for suffix in MODEL_SUFFIXES:
        try:
            return path(name + suffix)
        except FileNotFoundError:
            continue
    return None
