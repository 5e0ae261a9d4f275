"""``ltlrl``'s errors: the user's and the system's on one line (status 2), a closed pipe
quietly (141), the package's own bugs with a traceback and how to report them."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from ltlrl.cli import main

ROOT = Path(__file__).resolve().parents[1]
ENV = {"PYTHONPATH": str(ROOT / "src")}
EX1 = str(ROOT / "examples" / "example1.json")


def ltlrl(*argv, **kwargs) -> subprocess.CompletedProcess:
    if "stdout" not in kwargs:
        kwargs["capture_output"] = True
    return subprocess.run(
        [sys.executable, "-m", "ltlrl", *argv], text=True, cwd=ROOT, env=ENV, **kwargs
    )


def one_line_error(proc: subprocess.CompletedProcess, needle: str) -> str:
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ltlrl: error: "), proc.stderr
    assert needle in lines[0], lines[0]
    return lines[0]


def test_hoa_of_a_reserved_proposition_name_is_one_line():
    proc = ltlrl("translate", "G F epsilon & G !b", "--format", "hoa")
    one_line_error(proc, 'proposition name "epsilon" is reserved')
    assert proc.stdout == ""


def test_a_full_disk_is_one_line():
    with open("/dev/full", "w") as full:
        proc = ltlrl("translate", "G F a", stdout=full, stderr=subprocess.PIPE)
    one_line_error(proc, "cannot write the output: No space left on device")


def test_a_closed_pipe_exits_quietly_with_141():
    proc = subprocess.Popen(
        [sys.executable, "-m", "ltlrl", "translate", "G F a & G F b", "--format", "hoa"],
        cwd=ROOT,
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    proc.stdout.close()  # the reader has gone before the first write
    assert proc.wait(timeout=60) == 141
    assert proc.stderr.read() == ""


def test_an_internal_bug_shows_its_traceback_and_how_to_report_it(monkeypatch, capsys):
    """A ValueError from inside ltlrl is a bug, not bad input: before, the CLI caught
    every (ValueError, TypeError) of learn and posed it as a usage error."""
    import ltlrl.pipeline

    def broken(*args, **kwargs):
        raise ValueError("an internal inconsistency")

    monkeypatch.setattr(ltlrl.pipeline, "learn", broken)
    assert main(["learn", EX1, "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err
    assert "ValueError: an internal inconsistency" in err
    assert "this is a bug in ltlrl" in err and "please report it" in err


def test_a_corrupt_checkpoint_is_named_in_user_terms(tmp_path):
    assert (
        main(
            [
                "learn",
                EX1,
                "--recipe",
                "paper",
                "--episodes",
                "20",
                "--out",
                str(tmp_path / "run"),
                "--quiet",
            ]
        )
        == 0
    )
    (tmp_path / "run" / "checkpoint.npz").write_bytes(b"not a checkpoint at all" * 10)
    proc = ltlrl("learn", EX1, "--resume", str(tmp_path / "run"), "--quiet")
    line = one_line_error(proc, "is damaged or not an ltlrl checkpoint")
    assert "allow_pickle" not in line and "pickle" not in line


def test_resume_with_another_model_says_so_without_internal_names(tmp_path):
    run = str(tmp_path / "run")
    assert (
        main(["learn", EX1, "--recipe", "paper", "--episodes", "20", "--out", run, "--quiet"]) == 0
    )
    proc = ltlrl(
        "learn",
        str(ROOT / "examples" / "case1.toml"),
        "--ltl",
        "G F t",
        "--resume",
        run,
        "--out",
        str(tmp_path / "other"),
        "--quiet",
    )
    line = one_line_error(proc, "the model differs from the run's: states")
    for internal in ("num_keys", "width", "num_states", "(state) vs"):
        assert internal not in line


def test_resume_with_another_setting_names_its_flag(tmp_path):
    run = str(tmp_path / "run")
    assert (
        main(["learn", EX1, "--recipe", "paper", "--episodes", "20", "--out", run, "--quiet"]) == 0
    )
    proc = ltlrl("learn", EX1, "--resume", run, "--r-f", "0.5", "--quiet")
    one_line_error(proc, "r_f (--r-f) was 0.99 in it, not 0.5")


def test_a_missing_prism_constant_names_the_cli_flag(tmp_path):
    pytest.importorskip("stormpy")
    path = tmp_path / "m.prism"
    path.write_text(
        "dtmc\nconst int N;\nmodule m\n  x : [0..N] init 0;\n"
        "  [step] x<N -> 1:(x'=x+1);\n  [done] x=N -> true;\nendmodule\n"
        'label "goal" = x=N;\n'
    )
    line = one_line_error(
        ltlrl("check", str(path), "--ltl", "F goal"),
        "undefined constant N: give it a value with --const N=...",
    )
    assert "constants=" not in line


def test_bad_settings_are_one_line_without_a_wholesale_catch():
    one_line_error(
        ltlrl("learn", EX1, "--target", "2", "--quiet"),
        "argument --target: must be number in (0, 1] or none, not 2.0",
    )
    one_line_error(
        ltlrl("learn", EX1, "--steps", "0", "--quiet"),
        "argument --steps: must be int ≥ 1 or none, not 0",
    )


def test_a_ctrl_c_inside_an_import_counts_as_an_interrupt():
    """A SIGINT while an import creates a class reaches the CLI as the RuntimeError
    "Error calling __set_name__" around the KeyboardInterrupt (seen in the Ctrl-C fault
    test, during matplotlib's import): an interrupt, not an internal error."""
    from ltlrl.cli import _interrupted

    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as cause:
            raise RuntimeError("Error calling __set_name__") from cause
    except RuntimeError as exc:
        assert _interrupted(exc)
    assert not _interrupted(ValueError("not an interrupt"))
