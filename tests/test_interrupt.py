"""ltlrl.interrupt: a Ctrl-C swallowed by a callback is delivered again, never printed."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ltlrl.interrupt import exit_status, redelivered

ENV = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1] / "src")}


class _RaisesInDel:
    """Its destructor raises KeyboardInterrupt: Python cannot pass that on and hands it
    to ``sys.unraisablehook``, as with a Ctrl-C inside a ctypes callback."""

    def __del__(self) -> None:
        raise KeyboardInterrupt


def test_a_swallowed_ctrl_c_arrives_again_in_the_main_thread_and_nothing_is_printed(capsys):
    for _ in range(20):  # the failure this guards against was a race: try it often
        with pytest.raises(KeyboardInterrupt):
            with redelivered():
                _RaisesInDel()  # collected at once: the unraisable KeyboardInterrupt
                time.sleep(5)  # cut short by the delivery
        assert "Exception ignored" not in capsys.readouterr().err


def test_other_unraisable_errors_keep_their_hook(monkeypatch):
    seen = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: seen.append(u.exc_value))

    class RaisesValueError:
        def __del__(self) -> None:
            raise ValueError("boom")

    with redelivered():
        RaisesValueError()
    assert [type(e) for e in seen] == [ValueError]
    assert sys.unraisablehook is not None and seen[0].args == ("boom",)


class _HalfBuilt:
    """Like llvmlite's ObjectRef after a Ctrl-C cut its constructor short: ``__del__``
    fails on an attribute that was never set."""

    def __del__(self) -> None:
        del self._as_parameter_


_HalfBuilt.__del__.__module__ = "llvmlite.binding.ffi"


def test_a_half_built_llvmlite_object_collected_after_the_ctrl_c_prints_nothing(monkeypatch):
    seen = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: seen.append(u.exc_value))
    with pytest.raises(KeyboardInterrupt):
        with redelivered():
            raise KeyboardInterrupt
    _HalfBuilt()  # collected after the block, as at interpreter exit: dropped

    class RaisesValueError:
        def __del__(self) -> None:
            raise ValueError("boom")

    RaisesValueError()  # anything else still reaches the hook that was there
    assert [type(e) for e in seen] == [ValueError]


def test_a_half_built_object_is_reported_when_no_ctrl_c_came(monkeypatch):
    seen = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: seen.append(u.exc_value))
    with redelivered():
        pass
    _HalfBuilt()
    assert [type(e) for e in seen] == [AttributeError]


def test_an_error_after_a_swallowed_ctrl_c_is_the_ctrl_c(monkeypatch):
    """numba cut mid-compile fails on its own half-built state before the Ctrl-C that
    cut it arrives again: the Ctrl-C is what is raised, the failure its cause."""
    monkeypatch.setattr("ltlrl.interrupt._REDELIVER_AFTER", 60.0)  # not before the error
    with pytest.raises(KeyboardInterrupt) as caught:
        with redelivered():
            _RaisesInDel()
            raise RuntimeError("no compiled object yet for <Library '_grow'>")
    assert isinstance(caught.value.__cause__, RuntimeError)


def test_a_ctrl_c_swallowed_as_the_block_ends_is_raised_when_it_ends(monkeypatch):
    monkeypatch.setattr("ltlrl.interrupt._REDELIVER_AFTER", 60.0)
    with pytest.raises(KeyboardInterrupt):
        with redelivered():
            _RaisesInDel()
    time.sleep(0.1)  # and the redelivery, cancelled, never comes


def test_a_ctrl_c_delivered_again_and_handled_in_the_block_is_not_raised_at_its_end():
    """The learning loop catches the Ctrl-C delivered again and saves the run; the block
    then ends normally (was: a second KeyboardInterrupt, a second 'ltlrl: interrupted'
    line, after a Ctrl-C swallowed while numba loaded a kernel mid-run)."""
    handled = 0
    with redelivered():
        _RaisesInDel()
        try:
            time.sleep(5)  # cut short by the delivery
        except KeyboardInterrupt:
            handled += 1
        time.sleep(0.1)
    assert handled == 1


def test_an_error_with_no_ctrl_c_stays_an_error():
    with pytest.raises(RuntimeError):
        with redelivered():
            raise RuntimeError("a bug")


@pytest.mark.parametrize("status", [0, 2, 141])
def test_exit_status_exits_normally_unless_interrupted(status, monkeypatch):
    monkeypatch.setattr("os._exit", lambda code: pytest.fail("skipped the teardown"))
    with pytest.raises(SystemExit) as ended:
        exit_status(status)
    assert ended.value.code == status


def test_an_interrupted_process_ends_at_once_with_its_output_flushed(tmp_path):
    """After a Ctrl-C the interpreter's teardown is skipped (it can crash on a compile
    the Ctrl-C cut short): no atexit handler runs, and what was written is out."""
    script = (
        "import atexit, sys; from ltlrl.interrupt import exit_status; "
        "atexit.register(lambda: open(sys.argv[1], 'w').close()); "
        "sys.stdout.write('written'); exit_status(130)"
    )
    marker = tmp_path / "teardown-ran"
    done = subprocess.run(
        [sys.executable, "-c", script, str(marker)], capture_output=True, text=True, env=ENV
    )
    assert (done.returncode, done.stdout) == (130, "written")
    assert not marker.exists()
