"""Markdown tables of the committed benchmark results (``benchmarks/results/*.json``).

The documentation's benchmark tables are made here, from the JSON the benchmark scripts
wrote, never typed by hand: the docs build (``benchmarks/docs_hook.py``) replaces each
``<!-- table: NAME -->`` line of a page by ``render(NAME)``. From the shell,
``python3 benchmarks/tables.py NAME`` prints one (``--list`` names them).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

RESULTS = Path(__file__).resolve().parent / "results"


def _load(name: str) -> Any:
    return json.loads((RESULTS / name).read_text())


def _md(head: Sequence[str], rows: Sequence[Sequence[object]], align: str) -> str:
    """A Markdown table; ``align`` has one ``l`` or ``r`` per column."""
    rule = ["---:" if a == "r" else "---" for a in align]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(rule) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def _num(x: float | None, spec: str) -> str:
    return "–" if x is None else format(x, spec)


def suite() -> str:
    """Each recipe on ``benchmarks/suite.py`` (the model as a simulator only)."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from suite import summarise

    runs: list[dict] = []
    commands = []
    for path in sorted(RESULTS.glob("suite_*.json")):
        data = json.loads(path.read_text())
        runs += data["runs"]
        commands.append(" ".join(data.get("command", [])) or path.name)
    rows = []
    for recipe in dict.fromkeys(r["recipe"] for r in runs):
        s = summarise([r for r in runs if r["recipe"] == recipe])
        rows.append(
            [
                f"`{recipe}`",
                f"{s['runs']:,}",
                _num(s["success_rate"], ".1%"),
                _num(s["steps_median"], ",.0f"),
                _num(s["steps_p90"], ",.0f"),
                _num(s["seconds_median"], ".2f"),
                _num(s["seconds_p90"], ".2f"),
                _num(s["value_within"], ".0%"),
                _num(s["worst_ratio"], ".3f"),
            ]
        )
    head = ["recipe", "runs", "success", "median steps", "p90 steps", "median s", "p90 s"]
    head += ["\\|U(x0) − P\\| ≤ 0.05", "worst P/Pmax"]
    return _md(head, rows, "lrrrrrrrr")


def table1() -> str:
    """The paper's Table I, learned by the default learner without the model."""
    data = _load("table1_model_based.json")
    rows = [
        [
            f"{r['side']} × {r['side']}",
            f"{r['states']:,}",
            f"{r['steps']:,}",
            f"{r['seconds']:.1f}",
            f"{r['probability']:.4g} ({r['pmax']:.4g})",
            _num(r.get("lower_bound"), ".4g"),
            _num(r.get("upper_bound"), ".4g"),
            r.get("stop_reason", "–"),
        ]
        for r in data["runs"]
    ]
    head = ["grid", "MDP states", "steps", "seconds", "exact P of its policy (Pmax)"]
    head += ["certified P ≥", "certified Pmax ≤", "stop"]
    return _md(head, rows, "lrrrrrrl")


def toytext() -> str:
    """Gymnasium's toy-text maps learned through their own ``step``."""
    data = _load("toytext.json")
    rows = [
        [
            r["environment"],
            f"`{r['task']}`",
            f"`{r['learner']}`",
            f"{r['pmax']:.4g}",
            f"{r['median_probability']:.4g}",
            f"{r['success_rate']:.0%}",
            f"{r['median_steps']:,}",
            f"{r['median_seconds']:.1f}",
        ]
        for r in data["rows"]
    ]
    head = ["environment", "task", "learner", "Pmax", "median P", "≥ 0.99·Pmax"]
    head += ["median steps", "median s"]
    return _md(head, rows, "lllrrrrr")


TABLES: dict[str, Callable[[], str]] = {"suite": suite, "table1": table1, "toytext": toytext}


def render(name: str) -> str:
    """The table ``name`` as Markdown; a ``KeyError`` naming the known tables otherwise."""
    try:
        make = TABLES[name]
    except KeyError:
        raise KeyError(f"no results table {name!r}: known are {sorted(TABLES)}") from None
    return make()


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("name", nargs="?", help="the table to print")
    ap.add_argument("--list", action="store_true", help="name the tables")
    args = ap.parse_args(argv)
    if args.list or not args.name:
        print("\n".join(sorted(TABLES)))
        return 0
    print(render(args.name))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
