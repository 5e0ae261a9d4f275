"""Exact Pmax on growing grids: how ltlrl's analysis scales with the model.

Case 2's task on the case-2 map refined from 10 × 10 to 200 × 200 cells. For each size:
ltlrl in this process (translate, build the EP-MDP, MECs, Pmax), with the product's
size. Prints a table and writes JSON.

The comparison with Storm is ``benchmarks/check_vs_storm.py`` (whole processes, Storm
reading explicit DRN). ``--storm-prism-per-cell`` adds the old column: Storm on the
PL-MDP exported as a PRISM program with one guarded command per cell, which is the
slowest way into Storm (its parser and builder dominate); it measures that, not Storm.

    python benchmarks/check_scaling.py [--sizes 10,20,50,100,200] [--storm-prism-per-cell]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "tests"))

import numpy as np  # noqa: E402

from ltlrl import atomic  # noqa: E402
from ltlrl.analysis import max_probability  # noqa: E402
from ltlrl.logic import formula as fm  # noqa: E402
from ltlrl.logic import parse  # noqa: E402
from ltlrl.models import load_grid_toml  # noqa: E402
from ltlrl.models.export import distinct_labels, to_prism  # noqa: E402


def storm_pmax_prism_per_cell(model, task) -> tuple[float, float, int]:
    """Storm's Pmax from the initial state of ``model`` exported as a PRISM program with
    a command per cell (the slowest input for Storm): (value, seconds, Storm states)."""
    import stormpy

    t0 = time.perf_counter()
    labels = distinct_labels(model)
    lo, hi = model.label_ptr[model.initial], model.label_ptr[model.initial + 1]
    if model.initial_label is not None:
        starts = [(int(np.searchsorted(labels, model.initial_label)), 1.0)]
    else:
        starts = [
            (int(np.searchsorted(labels, m)), float(p))
            for m, p in zip(model.label_set[lo:hi], model.label_prob[lo:hi])
        ]
    rename = {p: fm.ap(f"p{i}") for i, p in enumerate(model.props)}

    def sub(f):
        if f.kind == fm.AP:
            return rename[f.name]
        return fm.rebuild(f.kind, [sub(c) for c in f.children]) if f.children else f

    from storm_oracle import to_storm_ltl

    text = to_storm_ltl(sub(task))
    value = 0.0
    states = 0
    for index, weight in starts:
        program = (
            stormpy.parse_prism_program_from_string(to_prism(model, index))
            if hasattr(stormpy, "parse_prism_program_from_string")
            else None
        )
        if program is None:
            fd, path = tempfile.mkstemp(suffix=".prism")
            with os.fdopen(fd, "w") as fh:
                fh.write(to_prism(model, index))
            program = stormpy.parse_prism_program(path)
            os.unlink(path)
        props = stormpy.parse_properties(f"Pmax=? [ {text} ]", program)
        built = stormpy.build_model(program, props)
        states = built.nr_states
        result = stormpy.model_checking(built, props[0])
        value += weight * result.get_value(built.initial_states[0])
    return value, time.perf_counter() - t0, states


def _write(out: Path, data: dict) -> None:
    """Atomic write: a long run interrupted later keeps every finished row."""
    atomic.write_json(out, data)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--sizes",
        default="10,20,50,100,200",
        help="grid sides, multiples of 5 (the case-2 map is 5 × 5)",
    )
    ap.add_argument(
        "--storm-prism-per-cell",
        action="store_true",
        help="also time Storm on a PRISM program with a command per cell (its slowest input)",
    )
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "check_scaling.json"))
    args = ap.parse_args(argv)
    task = parse("G F Base1 & G F Base2 & G F Base3 & G !Obs")
    rows = []
    print(
        f"{'grid':>9} {'MDP':>7} {'product':>9} {'pmax':>8} {'ltlrl s':>8} "
        + (f"{'Storm':>8} {'PRISM/cell s':>12} {'ratio':>6}" if args.storm_prism_per_cell else "")
    )
    for side in (int(x) for x in args.sizes.split(",")):
        if side % 5:
            raise SystemExit("sizes must be multiples of 5")
        t0 = time.perf_counter()
        model = load_grid_toml(ROOT / "examples" / "case2.toml", refine=side // 5)
        res = max_probability(model, task)
        ours = time.perf_counter() - t0
        row = {
            "side": side,
            "mdp_states": model.num_states,
            "product_states": int(res.product.num_states),
            "product_transitions": int(res.product.num_transitions),
            "pmax": float(res.pmax),
            "ltlrl_seconds": ours,
        }
        if args.storm_prism_per_cell:
            sv, st, sn = storm_pmax_prism_per_cell(model, task)
            row.update(
                storm_input="PRISM program, one command per cell (Storm's slowest input)",
                storm_pmax=sv,
                storm_seconds=st,
                storm_states=sn,
                ratio=st / ours,
                agree=abs(sv - res.pmax) < 1e-6,
            )
        rows.append(row)
        storm = (
            f"{row['storm_pmax']:8.5f} {row['storm_seconds']:12.2f} {row['ratio']:6.1f}"
            if "storm_pmax" in row
            else ""
        )
        print(
            f"{side:>4}x{side:<4} {row['mdp_states']:7d} {row['product_states']:9d} "
            f"{row['pmax']:8.5f} {ours:8.2f} {storm}",
            flush=True,
        )
        _write(Path(args.out), {"task": str(task), "rows": rows})  # after every size
    if args.storm_prism_per_cell:
        print("(ratio = Storm seconds on a PRISM program per cell / ltlrl seconds)")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
