"""MkDocs hook: every ``<!-- table: NAME -->`` line of a page becomes the table
``benchmarks/tables.py`` makes from the committed results JSON."""

from __future__ import annotations

import re
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import tables  # noqa: E402

_MARK = re.compile(r"^<!-- table: ([\w-]+) -->$", re.M)


def on_page_markdown(markdown: str, **_kwargs: object) -> str:
    return _MARK.sub(lambda m: tables.render(m.group(1)), markdown)
