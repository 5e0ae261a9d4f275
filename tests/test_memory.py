"""ltlrl.memory.release: freed heap pages go back to the system (glibc only)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ltlrl import memory

SRC = Path(__file__).resolve().parents[1] / "src"

# In a child whose allocator serves arrays below 32 MB from its heap and never trims it
# on its own (glibc's tunables, set before it starts): 20 arrays of 4 MB are written and
# freed, then release() is called; VmRSS after each step.
CHILD = """
import json
import numpy as np
from ltlrl import memory

def rss():
    with open("/proc/self/status") as f:
        return next(int(l.split()[1]) / 1024 for l in f if l.startswith("VmRSS:"))

arrays = [np.ones(1 << 19) for _ in range(20)]
full = rss()
del arrays
freed = rss()
memory.release()
print(json.dumps([full, freed, rss()]))
"""


@pytest.mark.skipif(
    not sys.platform.startswith("linux") or memory._TRIM is None, reason="glibc's malloc_trim"
)
def test_release_returns_the_pages_of_freed_arrays():
    env = {
        **os.environ,
        "PYTHONPATH": str(SRC),
        "MALLOC_MMAP_THRESHOLD_": str(32 << 20),
        "MALLOC_TRIM_THRESHOLD_": str(1 << 40),
    }
    out = subprocess.run(
        [sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, check=True
    )
    full, freed, after = json.loads(out.stdout)
    assert full - freed < 20  # the allocator kept the 80 MB, counted as resident...
    assert freed - after > 60  # ...until release() handed them back


def test_release_changes_no_array():
    a = np.arange(1 << 20, dtype=np.int64)
    memory.release()
    np.testing.assert_array_equal(a, np.arange(1 << 20, dtype=np.int64))
