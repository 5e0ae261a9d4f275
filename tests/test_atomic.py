"""Atomic writes: the umask decides a new file's mode, a replaced file keeps its own."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from ltlrl.atomic import check_writable, write_text

ROOT = Path(__file__).resolve().parents[1]


def mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


@pytest.mark.parametrize("umask,expected", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_new_files_respect_the_umask(tmp_path, umask, expected):
    """Before, every output was created 0600 (the temporary file's mode) whatever the
    umask. A child process, so that the test's own umask stays as it is."""
    target = tmp_path / "out.txt"
    code = (
        "import os, sys; os.umask(int(sys.argv[2], 8)); "
        "from ltlrl.atomic import write_text; write_text(sys.argv[1], 'x')"
    )
    subprocess.run(
        [sys.executable, "-c", code, str(target), oct(umask)[2:]],
        check=True,
        env={"PYTHONPATH": str(ROOT / "src")},
    )
    assert mode(target) == expected and target.read_text() == "x"


def test_a_replaced_file_keeps_its_mode(tmp_path):
    target = tmp_path / "kept.txt"
    target.write_text("old")
    os.chmod(target, 0o640)
    write_text(target, "new")
    assert mode(target) == 0o640 and target.read_text() == "new"


def test_check_writable_creates_the_folder_and_leaves_nothing(tmp_path):
    folder = check_writable(tmp_path / "a" / "b")
    assert folder.is_dir() and list(folder.iterdir()) == []
    (tmp_path / "file").write_text("")
    with pytest.raises(OSError):
        check_writable(tmp_path / "file" / "sub")
