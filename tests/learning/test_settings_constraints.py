"""Every settings field's declared constraint refuses what it should, in one clear error
naming the field and the constraint, however the value arrives: the API (``resolve``),
the command line (exit status 2, one line on stderr, no traceback) and a sweep file.

The bad values are derived from each field's declaration (its type and constraint), not
listed by hand, so a new field is covered as soon as it is declared."""

from __future__ import annotations

import dataclasses
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

from ltlrl.cli import main
from ltlrl.errors import SettingsError, SweepError
from ltlrl.learning.settings import (
    RECIPES,
    Interval,
    Loop,
    ModelBased,
    Options,
    QLearning,
    Sampling,
    Schedule,
    describe,
    flag_fields,
    resolve,
)
from ltlrl.sweep.spec import load_sweep

ROOT = Path(__file__).resolve().parents[2]
EX1 = str(ROOT / "examples" / "example1.json")

#: A recipe of each learner's settings class (its first), for the API and the command
#: line: a new learner's class is covered as soon as it has a recipe.
RECIPE_OF: dict[type, str] = {}
for _name, _recipe in RECIPES.items():
    RECIPE_OF.setdefault(type(_recipe), _name)
LEARNERS = tuple(RECIPE_OF)


def _kinds(f: dataclasses.Field) -> set[str]:
    return {k.strip() for k in str(f.type).split("|")}


def bad_values(f: dataclasses.Field, text: bool = False) -> list:
    """Values the declaration of ``f`` refuses: of another type, outside its interval,
    not one of its options, not a schedule, None where None is not allowed. ``text``:
    for a channel that reads text (a flag, a sweep file), where digits are a number."""
    kinds, c = _kinds(f), f.metadata["constraint"]
    out: list = []
    if "None" not in kinds:
        out.append(None)
    if isinstance(c, Schedule):
        return out + ["nonsense", -1.0, 2.0, True]
    if isinstance(c, Options):
        return out + ["no-such-option", 3]
    if "bool" in kinds:
        return out + ["yes", 1]
    out += ["x", True]
    if "int" in kinds:
        out += [1.5] + ([] if text else ["7"])  # for the API a text is no number
    else:
        out += [math.nan] + ([] if text else ["0.5"])
    if isinstance(c, Interval):
        left, right = c.closed in ("both", "left"), c.closed in ("both", "right")
        if c.low is not None:
            out.append(c.low - 1 if left else c.low)
        if c.high is not None:
            out.append(c.high + 1 if right else c.high)
    off = f.metadata["off"]  # read as None (target = 0: never), so not a bad value
    return [v for v in out if off is None or isinstance(v, bool | str | None) or v != off]


def good_values(f: dataclasses.Field) -> list:
    """Values on the edge of the declaration that it accepts (a closed end, None)."""
    kinds, c = _kinds(f), f.metadata["constraint"]
    out: list = [None] if "None" in kinds else []
    if isinstance(c, Options):
        out += list(c.values)
    if isinstance(c, Interval):
        if c.low is not None and c.closed in ("both", "left"):
            out.append(int(c.low) if "int" in kinds else c.low)
        if c.high is not None and c.closed in ("both", "right"):
            out.append(c.high)
    return out


CASES = [
    pytest.param(cls, f, v, id=f"{cls.__name__}.{f.name}={v!r}")
    for cls in LEARNERS
    for f in dataclasses.fields(cls)
    for v in bad_values(f)
]


def test_every_field_but_the_booleans_declares_a_constraint():
    """Every numeric field has an interval (at least: not NaN), every text field options
    or a schedule."""
    free = set()
    for cls in (Loop, *LEARNERS, Sampling):
        for f in dataclasses.fields(cls):
            if f.metadata["constraint"] is None and "bool" not in _kinds(f):
                free.add(f.name)
    assert free == set()
    assert {QLearning, ModelBased} <= set(LEARNERS) and len(CASES) > 150


def _refusal(exc: Exception, f: dataclasses.Field, name: str) -> None:
    text = str(exc)
    assert name in text and f"must be {describe(f)}" in text, text


@pytest.mark.parametrize("cls,f,value", CASES)
def test_the_api_refuses_it_naming_field_and_constraint(cls, f, value):
    with pytest.raises(SettingsError) as info:
        resolve(RECIPE_OF[cls], **{f.name: value})
    _refusal(info.value, f, f"setting {f.name!r}")


@pytest.mark.parametrize(
    "cls,f", [(c, f) for c in (*LEARNERS, Sampling) for f in dataclasses.fields(c)]
)
def test_values_on_the_edge_are_accepted(cls, f):
    together = {"m": 1} if f.name == "m2" else {}  # the rule between fields: m2 ≥ m
    for value in good_values(f):
        if cls is Sampling:
            Sampling(**{f.name: value}).validate()
        else:
            settings = resolve(RECIPE_OF[cls], **{f.name: value}, **together)
            assert getattr(settings, f.name) == value


def _flag_text(value) -> str:
    return "none" if value is None else str(value)


CLI_CASES = [
    pytest.param(cls, f, v, id=f"{cls.__name__}.{f.name}={v!r}")
    for cls in (*LEARNERS, Sampling)
    for f in (flag_fields(cls) if cls is not Sampling else dataclasses.fields(cls))
    if "bool" not in _kinds(f)  # --flag / --no-flag: no value to get wrong
    for v in bad_values(f, text=True)
    if not isinstance(v, bool)  # the text 'True' is just another bad text
]


@pytest.mark.parametrize("cls,f,value", CLI_CASES)
def test_the_command_line_refuses_it_in_one_line(cls, f, value, capsys):
    flag = "--" + f.name.replace("_", "-")
    recipe = ["--recipe", RECIPE_OF[cls]] if cls in RECIPE_OF else []
    with pytest.raises(SystemExit) as info:  # refused by the flag's reader
        main(["learn", EX1, "--quiet", *recipe, flag, _flag_text(value)])
    assert info.value.code == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"ltlrl: error: argument {flag}: "), err
    assert f"must be {describe(f)}" in lines[0], lines[0]


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and math.isnan(value):
        return "nan"
    if isinstance(value, str):
        return f'"{value}"'
    return repr(value)


SWEEP_CASES = [
    pytest.param(cls, f, "none" if v is None else v, id=f"{cls.__name__}.{f.name}={v!r}")
    for cls in LEARNERS
    for f in dataclasses.fields(cls)
    for v in bad_values(f, text=True)  # TOML has no None: the text "none" stands for it
    if not (v is None and "bool" in _kinds(f))  # a boolean is never read from text
]


@pytest.mark.parametrize("cls,f,value", SWEEP_CASES)
def test_a_sweep_file_refuses_it_before_any_run(cls, f, value, tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(
        f'models = ["case1"]\nrecipes = ["{RECIPE_OF[cls]}"]\n[settings]\n'
        f"{f.name} = {_toml(value)}\n"
    )
    with pytest.raises(SweepError) as info:
        load_sweep(path)
    assert str(info.value).startswith(f"{path}: recipe {RECIPE_OF[cls]}: ")
    _refusal(info.value, f, f"setting {f.name!r}")


# -- the rule between fields, and the values given outside a settings object -------------
def test_m2_below_m_is_one_error_everywhere(tmp_path, capsys):
    needle = "setting 'm2' must be ≥ m (300) or none, not 200"
    with pytest.raises(SettingsError, match=re.escape(needle)):
        resolve("model-based", m=300, m2=200)
    argv = ["learn", EX1, "--quiet", "--recipe", "model-based", "--m", "300", "--m2", "200"]
    assert main(argv) == 2
    assert capsys.readouterr().err == f"ltlrl: error: {needle}\n"
    path = tmp_path / "s.toml"
    path.write_text('models = ["case1"]\nrecipes = ["model-based"]\n[vary]\nm2 = [500, 100]\n')
    with pytest.raises(SweepError, match="recipe model-based, m2 = 100: setting 'm2' must be"):
        load_sweep(path)


def test_tau_is_one_rule_with_one_message():
    """τ ≥ 1: the settings, the Gymnasium environments' max_steps and the flag."""
    import gymnasium

    import ltlrl
    from ltlrl.envs import ProductEnv
    from ltlrl.gym import EPMDPEnv

    refusal = "must be int ≥ 1 or none, not 0"
    with pytest.raises(SettingsError, match=f"setting 'steps' \\(τ\\) {refusal}"):
        resolve("robust", steps=0)
    with pytest.raises(SettingsError, match=f"max_steps \\(τ\\) {refusal}"):
        ProductEnv(gymnasium.make("FrozenLake-v1"), "F goal", max_steps=0)
    with pytest.raises(SettingsError, match=f"max_steps \\(τ\\) {refusal}"):
        EPMDPEnv(ltlrl.load_model("case1"), max_steps=0)


def test_p_min_and_delta_are_one_rule_with_one_message(tmp_path, capsys):
    """0 < p_min, δ < 1: the settings, the certificate and ``ltlrl certify``'s flags."""
    from ltlrl.certificate import certify_samples

    with pytest.raises(SettingsError, match=r"setting 'p_min' must be number in \(0, 1\), not 1"):
        resolve("model-based", p_min=1)
    with pytest.raises(SettingsError, match=r"delta \(δ\) must be number in \(0, 1\), not 0"):
        certify_samples(None, None, None, p_min=0.01, delta=0)  # refused before any use
    run = tmp_path / "run"
    assert main(["learn", EX1, "--recipe", "paper", "--episodes", "5", "--out", str(run)]) == 0
    capsys.readouterr()
    assert main(["certify", EX1, "--policy", str(run), "--p-min", "2"]) == 2
    err = capsys.readouterr().err
    assert err == "ltlrl: error: --p-min must be number in (0, 1), not 2.0\n"


def test_the_help_shows_each_constraint():
    proc = subprocess.run(
        [sys.executable, "-m", "ltlrl", "learn", "--help"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={"PYTHONPATH": str(ROOT / "src"), "COLUMNS": "1000", "PATH": ""},
    )
    assert proc.returncode == 0, proc.stderr
    lines: dict[str, str] = {}  # flag -> its entry (its help may start on the next line)
    flag = ""
    for line in proc.stdout.splitlines():
        if line.startswith("  -"):
            flag = line.split()[0]
            lines[flag] = line
        elif flag and line.startswith("    "):
            lines[flag] += " " + line.strip()
        else:
            flag = ""
    for cls in (*LEARNERS, Sampling):
        for f in flag_fields(cls):
            if "bool" in _kinds(f):
                continue
            line = lines["--" + f.name.replace("_", "-")]
            assert f"({describe(f)}; default " in line, line
    assert "(int ≥ 1 or none; default" in lines["--steps"]


def test_a_bad_value_through_the_real_command_is_one_line_without_a_traceback():
    env = {"PYTHONPATH": str(ROOT / "src"), "PATH": ""}
    for argv, needle in (
        (["--steps", "0"], "argument --steps: must be int ≥ 1 or none, not 0"),
        (["--recipe", "paper", "--gamma-f", "1.5"], "must be number in (0, 1], not 1.5"),
        (
            ["--recipe", "model-based", "--m", "300", "--m2", "200"],
            "setting 'm2' must be ≥ m (300) or none, not 200",
        ),
    ):
        proc = subprocess.run(
            [sys.executable, "-m", "ltlrl", "learn", EX1, "--quiet", *argv],
            capture_output=True,
            text=True,
            cwd=ROOT,
            env=env,
        )
        assert proc.returncode == 2 and "Traceback" not in proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and needle in lines[0], proc.stderr


def test_recipes_meet_their_declarations():
    for recipe in RECIPES.values():
        recipe.validate()
