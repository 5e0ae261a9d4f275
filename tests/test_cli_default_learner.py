"""The default learner (bounded) and the model-based one against their documentation
(issue 17, items 4, 6, 7; issue 20): flags that do not apply are refused, help shows every
recipe's values, a finished run's resume has nothing to do, totals add up over resumes,
progress names the stage, rates read at any size."""

from __future__ import annotations

import io
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from ltlrl.cli import main
from ltlrl.learning.settings import DEFAULT_RECIPE, RECIPES
from ltlrl.learning.state import LearningState

ROOT = Path(__file__).resolve().parents[1]
EX1 = str(ROOT / "examples" / "example1.json")


def ltlrl(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "ltlrl", *argv],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={"PYTHONPATH": str(ROOT / "src"), "PATH": "/usr/bin:/bin"},
    )


@pytest.mark.parametrize(
    "argv,named",
    [
        (["--target", "0.9"], "--target"),
        (["--target", "0"], "--target"),
        (["--settle", "3"], "--settle"),
        (["--recipe", "model-based-tight", "--epsilon", "0.2"], "--epsilon"),
        (["--recipe", "robust", "--m", "5"], "--m"),
    ],
)
def test_a_flag_that_does_not_apply_is_refused_on_one_line(argv, named, capsys):
    assert main(["learn", "example1", "--quiet", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("ltlrl: error: ")
    assert f"{named} does not apply to recipe" in err[0]
    if named in ("--target", "--settle"):  # refused by the default recipe, with its reason
        assert f"to recipe {DEFAULT_RECIPE} " in err[0]
        assert f"the {DEFAULT_RECIPE} learner stops by itself" in err[0]


def _help_values(help_text: str, flag: str) -> str:
    """The '(... default ...)' text of ``flag`` in ``ltlrl learn --help`` (after what
    the flag accepts: '(int ≥ 1; default 200)')."""
    flat = " ".join(help_text.split())
    m = re.search(
        re.escape(flag) + r" [A-Z_]+ .*?[(;] ?default (.*?)\)(?: --|$| [a-z-]+ settings)", flat
    )
    assert m, flag
    return m.group(1)


def test_help_shows_every_recipes_value_the_default_first(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "2000")  # one line per flag: no wrapping at hyphens
    with pytest.raises(SystemExit):
        main(["learn", "--help"])
    text = capsys.readouterr().out
    episodes = _help_values(text, "--episodes")
    assert DEFAULT_RECIPE == "bounded"
    assert episodes.startswith(f"bounded {RECIPES['bounded'].episodes}; robust 50000")
    mb = RECIPES["model-based"].episodes
    for name in ("paper", "zeta-reach", "kc"):
        assert f"{name} {RECIPES[name].episodes}" in episodes
    assert f"model-based, model-based-tight {mb}" in episodes
    assert _help_values(text, "--m") == str(RECIPES["model-based"].m)
    assert _help_values(text, "--top-up") == "model-based choices; model-based-tight states"
    assert _help_values(text, "--gap") == "model-based none; model-based-tight 0.01"
    # --target is a Q-learning stop rule: only Q-learning recipes are listed for it.
    assert _help_values(text, "--target") == "robust 0.99; paper, zeta-reach, kc none"


def _files(run: Path) -> dict[str, tuple[bytes, int]]:
    return {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in sorted(run.iterdir())}


def test_a_finished_model_based_run_has_nothing_to_do_and_keeps_its_record(tmp_path):
    run = tmp_path / "run"
    first = ltlrl("learn", "case2", "--out", str(run), "--quiet")
    assert first.returncode == 0, first.stderr
    assert "stopped: converged after" in first.stdout
    before = _files(run)
    for extra in ([], ["--episodes", "5000"]):
        again = ltlrl("learn", "case2", "--resume", str(run), "--quiet", *extra)
        assert again.returncode == 0 and again.stderr == ""
        (line,) = again.stdout.strip().splitlines()
        assert line.startswith(f"nothing to do: the run in {run} already stopped (converged")
        assert _files(run) == before  # not rewritten, not even touched
    again = ltlrl("learn", "case2", "--resume", str(run), "--quiet", "--json")
    recorded = json.loads((run / "result.json").read_text())
    assert json.loads(again.stdout)["seconds"] == pytest.approx(recorded["seconds"], abs=1e-5)


def test_an_episode_cap_resumes_to_the_learners_own_stop_bit_for_bit(tmp_path, capsys):
    """The resume example of ``docs/learning.md``, with the default learner."""
    whole, part = tmp_path / "whole", tmp_path / "part"
    assert main(["learn", "case2", "--out", str(whole), "--quiet", "--json"]) == 0
    assert (
        main(["learn", "case2", "--episodes", "500", "--out", str(part), "--quiet", "--json"]) == 0
    )
    assert main(["learn", "case2", "--resume", str(part), "--quiet", "--json"]) == 0
    assert (
        main(["learn", "case2", "--episodes", "5000", "--resume", str(part), "--quiet", "--json"])
        == 0
    )
    w, p, nothing, rest = (json.loads(x) for x in capsys.readouterr().out.splitlines())
    assert p["stop_reason"] == "budget" and p["episodes"] == 500
    assert "nothing_to_do" in nothing and "--episodes N runs N more" in nothing["nothing_to_do"]
    assert rest["stop_reason"] == w["stop_reason"] == "converged"
    assert rest["episodes"] == w["episodes"] and rest["steps"] == w["steps"]
    assert (whole / "q.npz").read_bytes() == (part / "q.npz").read_bytes()
    assert (whole / "curves.csv").read_text() == (part / "curves.csv").read_text()


@pytest.mark.parametrize("recipe", ["paper", "model-based"])
def test_totals_add_up_over_resumes(recipe, tmp_path, capsys):
    run = tmp_path / "run"
    cap = "40" if recipe == "paper" else "300"
    assert (
        main(
            [
                "learn",
                "case2",
                "--recipe",
                recipe,
                "--episodes",
                cap,
                "--out",
                str(run),
                "--quiet",
                "--json",
            ]
        )
        == 0
    )
    first = json.loads(capsys.readouterr().out)
    s1 = LearningState.load(run / "checkpoint.npz")
    assert (
        main(["learn", "case2", "--resume", str(run), "--episodes", "200", "--quiet", "--json"])
        == 0
    )
    second = json.loads(capsys.readouterr().out)
    s2 = LearningState.load(run / "checkpoint.npz")
    recorded = json.loads((run / "result.json").read_text())
    assert recorded["seconds"] == second["seconds"]
    assert second["steps"] == s2.steps > first["steps"] == s1.steps
    # seconds: the first run's plus the resume's; the rate: all steps over all learning time
    assert second["seconds"] == pytest.approx(s2.run_seconds, abs=1e-6)
    assert s2.run_seconds > s1.run_seconds == pytest.approx(first["seconds"], abs=1e-6)
    assert second["steps_per_second"] == pytest.approx(s2.steps / s2.kernel_seconds)


def test_the_python_api_adds_up_its_totals_too():
    import ltlrl

    model = ltlrl.load_model("case1")
    a = ltlrl.learn(model, recipe="paper", episodes=30, verify=False)
    b = ltlrl.learn(model, recipe="paper", episodes=30, verify=False, resume=a)
    assert b.total_seconds == pytest.approx(a.total_seconds + b.seconds)
    assert b.total_steps_per_second == pytest.approx(b.steps / b.state.kernel_seconds)


@pytest.mark.parametrize(
    "rate,text",
    [
        (0.0, "0 steps/s"),
        (0.42, "0.4 steps/s"),
        (950, "950 steps/s"),
        (31_234, "31.2 k steps/s"),
        (49_999, "50.0 k steps/s"),
        (150_000, "150 k steps/s"),
        (2_400_000, "2.40 M steps/s"),
        (55e6, "55.0 M steps/s"),
    ],
)
def test_rates_read_at_any_size(rate, text):
    from ltlrl.progress import format_rate

    assert format_rate(rate) == text


def test_the_summary_prints_the_rate_with_its_unit(tmp_path):
    proc = ltlrl("learn", "case2", "--quiet")
    assert proc.returncode == 0, proc.stderr
    m = re.search(r"steps \((\d[\d.]*) ([kMG] )?steps/s, [\d.]+ s\)", proc.stdout)
    assert m, proc.stdout
    assert float(m.group(1)) > 0  # was '0.0 M steps/s' below 50,000 steps/s


def test_plain_progress_names_each_stage_and_what_ends_it():
    proc = ltlrl("learn", "case2", "--recipe", "model-based", "--progress", "plain")
    assert proc.returncode == 0
    lines = proc.stderr.splitlines()
    stages = [
        ln.split(":")[1].strip() for ln in lines if ln.startswith("ltlrl: ") and "steps (" in ln
    ]
    assert stages[0] == "exploring" and "planning" in stages and "topping up" in stages
    explore = next(ln for ln in lines if ln.startswith("ltlrl: exploring:"))
    assert re.search(r"\d[\d,]* choices in reach short of their samples", explore)
    assert not any("500000" in ln or "500,000" in ln for ln in lines)  # no episode cap as total
    assert all("\r" not in ln for ln in lines)  # lines for a log, not a redrawn bar
    quiet = ltlrl("learn", "case2", "--progress", "plain", "--quiet")
    assert quiet.returncode == 0 and quiet.stderr == ""


def test_plain_progress_of_the_default_names_its_bounds():
    """The bounded learner samples until its bounds meet: each line shows them."""
    proc = ltlrl("learn", "case3", "--progress", "plain")
    assert proc.returncode == 0
    lines = [ln for ln in proc.stderr.splitlines() if "steps (" in ln]
    assert lines and all(ln.startswith("ltlrl: sampling: bounds [") for ln in lines), lines
    shape = r"bounds \[[01]\.\d{4}, [01]\.\d{4}\] after \d+ checks;"
    assert all(re.search(shape, ln) for ln in lines)
    assert not any("10000000" in ln or "10,000,000" in ln for ln in lines)  # no episode cap


def test_plain_progress_of_q_learning_counts_episodes_of_its_budget():
    proc = ltlrl("learn", "case2", "--recipe", "paper", "--episodes", "300", "--progress", "plain")
    assert proc.returncode == 0
    assert re.search(r"^ltlrl: learning: episode [\d,]+ of 300, ", proc.stderr, re.M), proc.stderr


def test_a_redirected_stderr_stays_silent_for_a_short_run():
    """auto: plain lines only once a run has gone on for a while (AUTO_QUIET seconds)."""
    proc = ltlrl("learn", "case2")
    assert proc.returncode == 0 and proc.stderr == ""


def test_plain_lines_come_every_few_seconds_off_a_terminal(monkeypatch):
    """A long phase in a log: repeated lines, not silence."""
    import time

    from ltlrl.progress import Status

    log = io.StringIO()
    with Status(stream=log, mode="plain", every=0.6) as status:
        status.phase("building the product")
        time.sleep(2.0)
    lines = log.getvalue().splitlines()
    assert len(lines) >= 2 and all(ln.startswith("ltlrl: building the product... ") for ln in lines)
    silent = io.StringIO()
    with Status(stream=silent, mode="auto") as status:  # auto off a terminal: quiet at first
        status.phase("building the product")
        time.sleep(0.8)
    assert silent.getvalue() == ""


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_the_bar_on_a_terminal_names_the_stage_and_has_no_episode_total(monkeypatch, capsys):
    term = Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    assert main(["learn", "case2", "--recipe", "model-based", "--json"]) == 0
    text = term.getvalue()
    assert "exploring" in text and "choices in reach short" in text
    assert "certifying the final plan" in text
    assert "/500000" not in text and "500000" not in text and "ETA" not in text
    # The default: its bounds, and as the bar's last line the bounds it stopped on.
    term.seek(0)
    term.truncate()
    capsys.readouterr()
    assert main(["learn", "case3", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    text = term.getvalue()
    assert "sampling" in text and "ETA" not in text and "10000000" not in text
    last = text[: text.index("certifying the final plan")].rsplit("\r", 2)[-2]
    lo, up = result["lower_bound"], result["upper_bound"]
    assert "done" in last and f"certified gap: bounds [{lo:.4f}, {up:.4f}]" in last, last
