"""``ltlrl learn``: outputs, resume, JSON contract, errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ltlrl.cli import main

ROOT = Path(__file__).resolve().parents[1]
EX1 = str(ROOT / "examples" / "example1.json")


def test_learn_writes_every_output(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(
        [
            "learn",
            EX1,
            "--recipe",
            "paper",
            "--episodes",
            "300",
            "--out",
            str(out),
            "--json",
            "--quiet",
        ]
    )
    data = json.loads(capsys.readouterr().out)
    assert code == 0
    for key in (
        "estimated_probability",
        "policy_probability",
        "pmax",
        "episodes",
        "steps",
        "steps_per_second",
        "seconds",
    ):
        assert key in data
    assert data["pmax"] == pytest.approx(1.0) and data["policy_probability"] == pytest.approx(1.0)
    assert data["episodes"] == 300 and data["steps"] == 300 * 100
    for name in ("result.json", "policy.csv", "q.npz", "curves.csv", "checkpoint.npz"):
        assert (out / name).is_file(), name
    assert json.loads((out / "result.json").read_text())["episodes"] == 300
    assert len((out / "curves.csv").read_text().splitlines()) == 301
    assert "a01" in (out / "policy.csv").read_text() or "a02" in (out / "policy.csv").read_text()
    assert not list(out.glob("*.tmp"))
    with np.load(out / "q.npz") as z:  # the best verified checkpoint's policy, per row
        assert z["best_policy"].shape == z["policy"].shape
    assert data["best_episode"] is not None and data["best_episode"] <= 300


def test_resume_equals_uninterrupted(tmp_path, capsys):
    whole, part = tmp_path / "whole", tmp_path / "part"
    case1 = str(ROOT / "examples" / "case1.toml")
    run = ["learn", case1, "--quiet", "--json"]
    assert main([*run, "--episodes", "200", "--seed", "4", "--out", str(whole)]) == 0
    assert main([*run, "--episodes", "120", "--seed", "4", "--out", str(part)]) == 0
    assert main([*run, "--episodes", "80", "--resume", str(part)]) == 0
    episodes = [json.loads(line)["episodes"] for line in capsys.readouterr().out.splitlines()]
    assert episodes == [200, 120, 200]
    a, b = np.load(whole / "q.npz"), np.load(part / "q.npz")
    assert np.array_equal(a["q"], b["q"]) and np.array_equal(a["counts"], b["counts"])
    assert (whole / "curves.csv").read_text() == (part / "curves.csv").read_text()


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["learn", "missing.json"], "no such model file"),
        (["learn", EX1, "--ltl", "G F nowhere"], "does not declare"),
        (["learn", EX1, "--resume", "/nonexistent-run"], "no checkpoint"),
    ],
)
def test_learn_bad_input(argv, needle):
    proc = subprocess.run(
        [sys.executable, "-m", "ltlrl", *argv, "--quiet"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={"PYTHONPATH": str(ROOT / "src")},
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and needle in proc.stderr


def test_ctrl_c_keeps_a_checkpoint_that_resumes(tmp_path):
    import signal
    import time

    out = tmp_path / "run"
    # Compile the kernel first (numba's disk cache), so the run below is learning, not
    # compiling, when the interrupt comes.
    assert (
        main(
            [
                "learn",
                str(ROOT / "examples" / "case3.toml"),
                "--recipe",
                "robust",
                "--episodes",
                "5",
                "--target",
                "0",
                "--quiet",
            ]
        )
        == 0
    )
    env = {"PYTHONPATH": str(ROOT / "src"), "PATH": "/usr/bin:/bin"}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "ltlrl",
            "learn",
            str(ROOT / "examples" / "case3.toml"),
            "--recipe",
            "robust",
            "--episodes",
            "10000000",
            "--target",
            "0",
            "--out",
            str(out),
            "--quiet",
        ],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # a shell's background job inherits SIGINT ignored: undo that
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    time.sleep(12)  # well past start-up (about 3 s here, more on a loaded machine)
    proc.send_signal(signal.SIGINT)
    try:
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "--resume" in stderr
    summary = json.loads((out / "result.json").read_text())
    assert summary["stop_reason"] == "interrupted" and summary["episodes"] > 0
    code = main(
        [
            "learn",
            str(ROOT / "examples" / "case3.toml"),
            "--episodes",
            "10",
            "--target",
            "0",
            "--resume",
            str(out),
            "--quiet",
            "--json",
        ]
    )
    assert code == 0
    assert json.loads((out / "result.json").read_text())["episodes"] == summary["episodes"] + 10


def test_ldba_mode_learns_with_one_accepting_set(capsys):
    code = main(["learn", EX1, "--episodes", "300", "--ldba", "--json", "--quiet"])
    data = json.loads(capsys.readouterr().out)
    assert code == 0 and data["ldba"] and data["acceptance_sets"] == 1
    assert data["pmax"] == pytest.approx(1.0) and data["policy_probability"] == pytest.approx(1.0)
    code = main(["learn", EX1, "--episodes", "300", "--json", "--quiet"])
    assert json.loads(capsys.readouterr().out)["acceptance_sets"] == 2


@pytest.mark.parametrize(
    "name", ["example1.json", "case1.toml", "case2.toml", "case3.toml", "office.json"]
)
def test_default_learn_is_within_one_percent_of_pmax(name, capsys):
    """``ltlrl learn MODEL`` with nothing else: the default (bounded) learner stops by
    itself on a certified gap within 1 % of Pmax, its certified lower bound at most the
    exact probability and within 1 % of it; the model-based learner stops within 1 % of
    Pmax too; ``--recipe robust`` stops verified."""
    model = str(ROOT / "examples" / name)
    assert main(["learn", model, "--json", "--quiet"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["recipe"] == "bounded" and data["stop_reason"] == "converged"
    assert data["stop"] == "certified gap" and data["contradictions"] == 0
    p = data["policy_probability"]
    assert p >= 0.99 * data["pmax"] - 1e-9
    assert p - 0.01 - 1e-9 <= data["lower_bound"] <= p + 1e-9
    assert data["pmax"] - 1e-9 <= data["upper_bound"] <= data["lower_bound"] + 0.01 + 1e-9
    assert main(["learn", model, "--recipe", "model-based", "--json", "--quiet"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["recipe"] == "model-based" and data["stop_reason"] == "converged"
    assert data["policy_probability"] >= 0.99 * data["pmax"] - 1e-9
    assert abs(data["estimated_probability"] - data["policy_probability"]) <= 0.05
    assert main(["learn", model, "--recipe", "robust", "--json", "--quiet"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["recipe"] == "robust" and data["stop_reason"] == "verified"
    assert data["policy_probability"] >= 0.99 * data["pmax"] - 1e-9


def test_paper_recipe_is_algorithm_2_as_published(capsys):
    assert main(["learn", EX1, "--recipe", "paper", "--json", "--quiet"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["recipe"] == "paper" and data["stop_reason"] in ("budget", "converged")
    assert data["episodes"] <= 2000


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["learn", EX1, "--out", "OUT/not-a-dir/run"], "Not a directory"),
        (["reproduce", "example1", "--out", "OUT/not-a-dir"], "File exists"),
        (["reproduce", "example1", "--out", "OUT/r", "--jobs", "0"], "--jobs"),
        (["reproduce", "example1", "--out", "OUT/r", "--episodes", "-5"], "--episodes"),
    ],
)
def test_unusable_output_is_a_one_line_error(tmp_path, argv, needle):
    (tmp_path / "not-a-dir").write_text("a file")
    argv = [a.replace("OUT", str(tmp_path)) for a in argv]
    proc = subprocess.run(
        [sys.executable, "-m", "ltlrl", *argv, "--quiet"]
        if argv[0] == "learn"
        else [sys.executable, "-m", "ltlrl", *argv],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={"PYTHONPATH": str(ROOT / "src")},
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and needle in proc.stderr


def test_no_verify_then_check_policy(tmp_path, capsys):
    """A model-free run reports no exact numbers; ``ltlrl check --policy`` scores the
    policy it saved, exactly, and agrees with a verified run of the same seed."""
    case1 = str(ROOT / "examples" / "case1.toml")
    free, known = tmp_path / "free", tmp_path / "known"
    common = [
        "learn",
        case1,
        "--episodes",
        "300",
        "--seed",
        "2",
        "--quiet",
        "--json",
    ]
    assert main([*common, "--no-verify", "--out", str(free)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["policy_probability"] is None and data["pmax"] is None
    assert main([*common, "--out", str(known)]) == 0
    verified = json.loads(capsys.readouterr().out)
    assert main(["check", case1, "--policy", str(free), "--json"]) == 0
    checked = json.loads(capsys.readouterr().out)
    assert checked["policy_probability"] == pytest.approx(verified["policy_probability"], abs=1e-12)
    assert checked["pmax"] == pytest.approx(1.0) and checked["policy"] == str(free)
    assert main(["check", case1, "--policy", str(free)]) == 0
    assert "probability of the policy" in capsys.readouterr().out


def test_check_policy_that_does_not_fit(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["learn", EX1, "--episodes", "20", "--quiet", "--out", str(run)]) == 0
    capsys.readouterr()
    case1 = str(ROOT / "examples" / "case1.toml")
    assert main(["check", case1, "--ltl", "F G t", "--policy", str(run)]) == 2
    err = capsys.readouterr().err  # another task: the run's own is the only one it fits
    assert "was learned for the task G F r1 & G F r2, not F G t" in err
    assert len(err.strip().splitlines()) == 1
    assert main(["check", case1, "--policy", str(tmp_path / "nothing")]) == 2
    assert "holds no ltlrl learn result" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["--target", "2"], "argument --target: must be number in (0, 1] or none, not 2.0"),
        (["--steps", "0"], "argument --steps: must be int ≥ 1 or none, not 0"),
        (["--reward", "other"], "must be one of discount, zeta-reach, k-counter, not 'other'"),
    ],
)
def test_learn_bad_settings_one_line(argv, needle, capsys):
    with pytest.raises(SystemExit) as info:  # refused by the flag's reader
        main(["learn", EX1, "--quiet", "--episodes", "5", *argv])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1
