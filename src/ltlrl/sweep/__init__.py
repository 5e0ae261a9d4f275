"""Sweeps: many learning runs, each scored exactly, one tidy table (``ltlrl sweep``).

* :mod:`.engine` – :class:`Cell` (one run), :func:`run_cell` (learn model-free, score
  exactly), :func:`run_sweep` (in this process, in worker processes, or on Ray; resumable
  output folder, table and summary figure).
* :mod:`.spec` – the sweep file (TOML): :func:`load_sweep` expands it into cells.

``benchmarks/suite.py`` and ``ltlrl reproduce reward-density`` build their cells and run
them through the same engine.
"""

from ltlrl.sweep.engine import (
    AUTOMATA,
    CELL_COLUMNS,
    RESULT_COLUMNS,
    SUCCESS_RATIO,
    Cell,
    check_cells,
    columns,
    model_digest,
    read_records,
    run_cell,
    run_sweep,
    write_table,
)
from ltlrl.sweep.spec import Sweep, load_sweep

__all__ = [
    "AUTOMATA",
    "CELL_COLUMNS",
    "RESULT_COLUMNS",
    "SUCCESS_RATIO",
    "Cell",
    "Sweep",
    "check_cells",
    "columns",
    "load_sweep",
    "model_digest",
    "read_records",
    "run_cell",
    "run_sweep",
    "write_table",
]
