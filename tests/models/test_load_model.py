"""``load_model``: the loader chosen by suffix, and its errors."""

from __future__ import annotations

import sys
import types
from pathlib import Path

import pytest

import ltlrl.models as models
from ltlrl.models import GridInfo, ModelError, load_model

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_exports():
    for name in (
        "PLMDP",
        "GridInfo",
        "ModelError",
        "load_model",
        "load_plmdp_json",
        "load_grid_toml",
    ):
        assert name in models.__all__
        assert hasattr(models, name)


def test_dispatch_by_suffix(tmp_path):
    assert isinstance(load_model(EXAMPLES / "case1.toml").grid, GridInfo)
    assert load_model(str(EXAMPLES / "example1.json")).grid is None
    p = tmp_path / "UPPER.TOML"
    p.write_text("rows = 1\ncols = 2\nstart = [0, 0]\n")
    assert load_model(p).num_states == 2


def test_missing_file(tmp_path):
    with pytest.raises(ModelError, match=r"^no such model file: .*nothing\.json$"):
        load_model(tmp_path / "nothing.json")
    with pytest.raises(ModelError, match=r"^no such model file: .*nothing\.xyz$"):
        load_model(tmp_path / "nothing.xyz")


def test_unknown_suffix(tmp_path):
    p = tmp_path / "model.yaml"
    p.write_text("x: 1\n")
    with pytest.raises(
        ModelError,
        match=r"model\.yaml: unknown model file type '\.yaml' "
        r"\(expected one of \.json, \.toml, \.drn, \.prism, \.pm, "
        r"\.nm\)$",
    ):
        load_model(p)
    q = tmp_path / "model"
    q.write_text("x")
    with pytest.raises(ModelError, match=r"unknown model file type '\(no suffix\)'"):
        load_model(q)


def test_constants_only_for_prism():
    with pytest.raises(ModelError, match=r"constants can only be given for PRISM models"):
        load_model(EXAMPLES / "case1.toml", constants={"N": 3})


@pytest.mark.parametrize("suffix", [".prism", ".pm", ".nm"])
def test_prism_files_go_to_load_prism(tmp_path, monkeypatch, suffix):
    calls = []
    fake = types.ModuleType("ltlrl.models.prism")
    fake.load_prism = lambda path, constants=None: calls.append((path, constants)) or "model"
    monkeypatch.setitem(sys.modules, "ltlrl.models.prism", fake)
    p = tmp_path / f"m{suffix}"
    p.write_text("mdp\n")
    assert load_model(p, constants={"K": 2}) == "model"
    assert calls == [(p, {"K": 2})]


def test_error_in_file_is_named(tmp_path):
    p = tmp_path / "broken.json"
    p.write_text('{"format": "ltlrl-plmdp/1",\n "states": ["a"],\n}')
    with pytest.raises(ModelError, match=rf"^{p}: invalid JSON at line 3, column 1: "):
        load_model(p)
