"""Progress on stderr: a status line for the long silent phases, only on a terminal."""

from __future__ import annotations

import io
import sys
from pathlib import Path

from ltlrl.cli import main
from ltlrl.progress import Status

ROOT = Path(__file__).resolve().parents[1]


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_status_writes_only_to_a_terminal():
    log = io.StringIO()
    with Status(stream=log) as status:
        status.phase("building the product")
    assert log.getvalue() == ""
    term = Terminal()
    with Status(stream=term) as status:
        status.phase("building the product")
        status.phase("exact Pmax")
    text = term.getvalue()
    assert "\rltlrl: building the product... 0 s" in text
    assert "\rltlrl: exact Pmax... 0 s" in text
    assert text.endswith("\r")  # the line is erased at the end
    quiet = Terminal()
    with Status(enabled=False, stream=quiet) as status:
        status.phase("anything")
    assert quiet.getvalue() == ""


def test_check_shows_its_phases_on_a_terminal(monkeypatch, capsys):
    """``ltlrl check`` on a big model was silent until its answer."""
    term = Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    assert main(["check", "case2", "--json"]) == 0
    text = term.getvalue()
    for phase in (
        "loading case2",
        "translating the task",
        "building the product (25 states",
        "exact Pmax on",
    ):
        assert phase in text, text
    assert '"pmax": 1.0' in capsys.readouterr().out
    quiet = Terminal()
    monkeypatch.setattr(sys, "stderr", quiet)
    assert main(["check", "case2", "--json", "--quiet"]) == 0
    assert quiet.getvalue() == ""


def test_learn_says_what_it_prepares_then_shows_its_bar(monkeypatch):
    term = Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    assert main(["learn", "example1", "--recipe", "paper", "--episodes", "200"]) == 0
    text = term.getvalue()
    assert "preparing the learner on 3 states, the exact Pmax for checking" in text
    assert "200/200" in text  # tqdm's bar, once the first episodes ran


def test_nothing_reaches_a_redirected_stderr(capsys):
    """A log file used to collect every refresh of the progress bar."""
    assert main(["learn", "example1", "--recipe", "paper", "--episodes", "200"]) == 0
    assert main(["check", "case1"]) == 0
    assert capsys.readouterr().err == ""
