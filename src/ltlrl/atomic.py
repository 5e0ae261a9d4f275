"""Atomic file writes: a temporary file in the same folder, then a rename.

Readers never see a half-written file, and an interrupted run keeps the previous
version of every output. A new file gets the mode the umask allows (as ``open`` would
give it, e.g. 0644 under umask 022; a bare temporary file would be 0600); a replaced
file keeps its mode.
"""

from __future__ import annotations

import json
import os
import stat
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from typing import IO

_UMASK_LOCK = threading.Lock()


def _umask() -> int:
    try:  # Linux: read it without changing it
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    with _UMASK_LOCK:  # elsewhere reading the umask means setting it for a moment
        mask = os.umask(0o022)
        os.umask(mask)
    return mask


def _mode_for(path: Path) -> int:
    try:
        return stat.S_IMODE(path.stat().st_mode)
    except OSError:
        return 0o666 & ~_umask()


def atomic_write(path: str | os.PathLike[str], write: Callable[[IO[bytes]], object]) -> Path:
    """Call ``write(fh)`` on a temporary binary file, then rename it to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, _mode_for(path))
        with os.fdopen(fd, "wb") as fh:
            write(fh)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def check_writable(folder: str | os.PathLike[str]) -> Path:
    """Create ``folder`` if needed and make sure a file can be written in it (OSError if
    not, e.g. a read-only file system or a folder without write permission): checked
    before a long run rather than at its end."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    fd, probe = tempfile.mkstemp(dir=folder, prefix=".ltlrl-write-check.")
    os.close(fd)
    os.unlink(probe)
    return folder


def unwritable(folder: str | os.PathLike[str], exc: OSError) -> str:
    """Why :func:`check_writable` failed on ``folder``, in words: an existing folder
    that takes no files (``/proc``, a read-only mount) is not a missing one."""
    why = exc.strerror or str(exc)
    if Path(folder).is_dir():
        return f"the folder takes no new files ({why}); give another folder"
    return why


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    return atomic_write(path, lambda fh: fh.write(text.encode()))


def write_json(path: str | os.PathLike[str], data: object, indent: int | None = 1) -> Path:
    return write_text(path, json.dumps(data, indent=indent) + "\n")
