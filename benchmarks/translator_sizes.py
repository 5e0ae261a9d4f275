"""Our LDGBA sizes against Owl's published symmetric (EKS20) sizes, and translation time.

Reads ``../shared/data/owl-ldgba-sizes.json`` (Owl's ε-free state counts, generalized
Büchi, no portfolio), translates every formula with at most ``--max-atoms`` atoms, and
prints one row per formula plus totals. Writes the rows and a summary as JSON.

    python benchmarks/translator_sizes.py [--max-atoms 7] [--timeout 30] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from ltlrl import atomic  # noqa: E402
from ltlrl.automata import translate  # noqa: E402
from ltlrl.logic import parse  # noqa: E402

DATA = ROOT.parent / "shared" / "data" / "owl-ldgba-sizes.json"


def _measure(text: str) -> dict:
    t0 = time.perf_counter()
    aut = translate(text)
    seconds = time.perf_counter() - t0
    s = aut.stats()
    s["seconds"] = seconds
    return s


def _worker(text, conn):
    try:
        conn.send(("ok", _measure(text)))
    except Exception as exc:  # reported as a row, not a crash of the benchmark
        conn.send(("error", f"{type(exc).__name__}: {exc}"))


def measure_with_timeout(text: str, timeout: float) -> tuple[str, object]:
    """Translate in a child process so that a runaway formula cannot stall the run."""
    parent, child = mp.Pipe(duplex=False)
    proc = mp.get_context("fork").Process(target=_worker, args=(text, child))
    proc.start()
    if parent.poll(timeout):
        result = parent.recv()
    else:
        result = ("timeout", f"over {timeout:g} s")
    proc.join(0.1)
    if proc.is_alive():
        proc.kill()
        proc.join()
    return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-atoms", type=int, default=7)
    ap.add_argument("--timeout", type=float, default=30.0, help="seconds per formula")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "translator_sizes.json"))
    ap.add_argument("--quiet", action="store_true", help="print only the totals")
    args = ap.parse_args(argv)

    entries = json.loads(DATA.read_text())["formulas"]
    rows = []
    for e in entries:
        f = parse(e["formula"])
        if len(f.atoms()) > args.max_atoms:
            continue
        status, res = measure_with_timeout(e["formula"], args.timeout)
        row = {
            "formula": e["formula"],
            "owl_states": e["owl_symmetric_states"],
            "owl_sets": e["owl_symmetric_sets"],
            "status": status,
        }
        if status == "ok":
            row.update(
                ours_states=res["eps_free_states"],
                ours_sets=res["acceptance_sets"],
                states_with_jumps=res["states"],
                jumps=res["jumps"],
                ms=1000 * res["seconds"],
            )
        else:
            row["error"] = res
        rows.append(row)
        if not args.quiet:
            if status == "ok":
                mark = "" if row["ours_states"] <= row["owl_states"] else "  +"
                print(
                    f"{row['ours_states']:6d} {row['owl_states']:6d} {row['ms']:9.1f}  "
                    f"{e['formula']}{mark}"
                )
            else:
                print(
                    f"{'-':>6} {row['owl_states']:6d} {'-':>9}  {e['formula']}  [{status}: {res}]"
                )

    ok = [r for r in rows if r["status"] == "ok"]
    ours = sum(r["ours_states"] for r in ok)
    owl = sum(r["owl_states"] for r in ok)
    times = [r["ms"] for r in ok]
    summary = {
        "formulas": len(rows),
        "translated": len(ok),
        "failed": len(rows) - len(ok),
        "ours_eps_free_states": ours,
        "owl_symmetric_states": owl,
        "ratio": ours / owl if owl else None,
        "smaller": sum(r["ours_states"] < r["owl_states"] for r in ok),
        "equal": sum(r["ours_states"] == r["owl_states"] for r in ok),
        "larger": sum(r["ours_states"] > r["owl_states"] for r in ok),
        "sets_equal": sum(r["ours_sets"] == r["owl_sets"] for r in ok),
        "median_ms": statistics.median(times) if times else None,
        "p95_ms": statistics.quantiles(times, n=20)[-1] if len(times) > 1 else None,
        "max_ms": max(times) if times else None,
        "slowest": max(ok, key=lambda r: r["ms"])["formula"] if ok else None,
    }
    print()
    print(
        "| formulas | translated | ours ε-free | Owl EKS20 | ratio | smaller/equal/larger "
        "| median ms | p95 ms | max ms |"
    )
    print("|---:|---:|---:|---:|---:|---|---:|---:|---:|")
    print(
        f"| {summary['formulas']} | {summary['translated']} | {ours} | {owl} | "
        f"{summary['ratio']:.3f} | {summary['smaller']}/{summary['equal']}/{summary['larger']} | "
        f"{summary['median_ms']:.1f} | {summary['p95_ms']:.1f} | {summary['max_ms']:.0f} |"
    )
    print(f"slowest: {summary['slowest']}")
    out = atomic.write_json(args.out, {"summary": summary, "rows": rows})
    print(f"wrote {out}")
    return 0 if summary["failed"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
