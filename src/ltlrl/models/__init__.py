"""PL-MDP models: the array value, loaders for JSON, grid-world TOML and PRISM files."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

from ltlrl.models.errors import MissingConstantsError, ModelError
from ltlrl.models.grid import build_grid, load_grid_toml
from ltlrl.models.json_format import load_plmdp_json, plmdp_to_dict
from ltlrl.models.plmdp import PLMDP, GridInfo

PRISM_SUFFIXES = (".prism", ".pm", ".nm")
SUFFIXES = (".json", ".toml", ".drn") + PRISM_SUFFIXES


def load_model(
    path: str | os.PathLike[str], constants: Mapping[str, object] | str | None = None
) -> PLMDP:
    """Load a model file, choosing the loader by suffix (.json, .toml, .drn: Storm's
    explicit format, .prism/.pm/.nm),
    a bundled example by name (``"case1"``; :func:`ltlrl.models.bundled.names`), or a
    Gymnasium toy-text map by id (``"gym:FrozenLake8x8-v1"``; :mod:`.toytext`).

    ``constants`` (values for undefined PRISM constants) only applies to PRISM files.
    """
    if str(path).startswith("gym:"):
        if constants:
            raise ModelError(f"{path}: constants can only be given for PRISM models")
        from ltlrl.models.toytext import load_toytext

        return load_toytext(str(path))
    p = Path(path)
    if p.is_dir():
        raise ModelError(f"{p} is a folder, not a model file")
    if not p.is_file():
        from ltlrl.models import bundled

        a_name = not p.suffix and p.name == str(path)  # "case1", not "runs/x.toml"
        found = bundled.model_path(str(path)) if a_name else None
        if found is None:
            listing = ", ".join(bundled.names()) if a_name else ""
            raise ModelError(
                f"no such model file: {p}" + (f" (bundled examples: {listing})" if listing else "")
            )
        p = found
    suffix = p.suffix.lower()
    if suffix not in SUFFIXES:
        raise ModelError(
            f"{p}: unknown model file type {p.suffix or '(no suffix)'!r} "
            f"(expected one of {', '.join(SUFFIXES)})"
        )
    if suffix in PRISM_SUFFIXES:
        try:
            from ltlrl.models.prism import load_prism
        except ModuleNotFoundError as e:
            if e.name == "stormpy":
                raise ModelError(
                    f"{p}: reading PRISM files needs stormpy (pip install 'ltlrl[prism]')"
                ) from None
            if e.name != "ltlrl.models.prism":
                raise
            raise ModelError(f"{p}: PRISM import is not available in this installation") from None
        return load_prism(p, constants)
    if constants:
        raise ModelError(f"{p}: constants can only be given for PRISM models")
    if suffix == ".json":
        return load_plmdp_json(p)
    if suffix == ".drn":
        from ltlrl.models.drn import load_drn

        return load_drn(p)
    return load_grid_toml(p)


__all__ = [
    "PLMDP",
    "GridInfo",
    "MissingConstantsError",
    "ModelError",
    "build_grid",
    "load_grid_toml",
    "load_model",
    "load_plmdp_json",
    "plmdp_to_dict",
]
