"""The Mungojerrie suite: our own translation + exact Pmax against the published values.

For every row of ``../shared/data/mungojerrie/benchmarks.csv`` whose property parses as
LTL, loads the PRISM model (through stormpy), translates the property with ltlrl's own
translator, computes Pmax, and compares it with the csv's ``pmax``. Prints a table and
writes JSON.

    python benchmarks/mungojerrie_suite.py [--tolerance 1e-4] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from ltlrl import atomic  # noqa: E402
from ltlrl.analysis import max_probability  # noqa: E402
from ltlrl.logic import LTLSyntaxError, parse  # noqa: E402
from ltlrl.models import ModelError, load_model  # noqa: E402

SUITE = ROOT.parent / "shared" / "data" / "mungojerrie"
sys.path.insert(0, str(ROOT / "tests"))


def storm_direct(path: Path, formula) -> float | None:
    """Storm's own Pmax on the PRISM file (its own parser, builder and LTL automaton)."""
    try:
        import stormpy

        from storm_oracle import to_storm_ltl

        prog = stormpy.parse_prism_program(str(path), prism_compatibility=True)
        props = stormpy.parse_properties(f"Pmax=? [ {to_storm_ltl(formula)} ]", prog)
        built = stormpy.build_model(prog, props)
        return float(stormpy.model_checking(built, props[0]).get_value(built.initial_states[0]))
    except Exception:  # Storm's own limits (see tests/storm_oracle.py): reported as None
        return None


def rows() -> list[dict]:
    with open(SUITE / "benchmarks.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def run_row(row: dict) -> dict:
    out = {"model": row["model"], "property": row["property"], "expected": float(row["pmax"])}
    try:
        formula = parse(row["property"])
    except LTLSyntaxError as exc:
        out.update(status="not LTL", detail=str(exc))
        return out
    t0 = time.perf_counter()
    try:
        model = load_model(SUITE / row["model"])
        missing = [a for a in formula.atoms() if a not in model.props]
        if missing:
            out.update(status="not LTL", detail=f"atoms {missing} are not model labels")
            return out
        res = max_probability(model, formula)
    except ModelError as exc:
        out.update(status="model error", detail=str(exc))
        return out
    out.update(
        status="ok",
        pmax=float(res.pmax),
        seconds=time.perf_counter() - t0,
        product_states=int(res.product.num_states),
        mdp_states=int(model.num_states),
    )
    out["storm"] = storm_direct(SUITE / row["model"], formula)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tolerance", type=float, default=1e-4)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "mungojerrie.json"))
    args = ap.parse_args(argv)
    results = []
    print(
        f"{'model':40} {'csv pmax':>9} {'ours':>9} {'Storm':>9} {'states':>8} {'seconds':>8}"
        "  status"
    )
    for row in rows():
        r = run_row(row)
        if r["status"] == "ok":
            r["agrees"] = abs(r["pmax"] - r["expected"]) <= args.tolerance
            r["agrees_storm"] = r["storm"] is not None and abs(r["pmax"] - r["storm"]) <= 1e-6
            flag = "ok" if r["agrees"] else "differs from csv"
            storm = "-" if r["storm"] is None else f"{r['storm']:.6f}"
            flag += (
                ", = Storm"
                if r["agrees_storm"]
                else (", Storm n/a" if r["storm"] is None else ", DIFFERS FROM STORM")
            )
            print(
                f"{row['model'][7:47]:40} {r['expected']:9.6f} {r['pmax']:9.6f} {storm:>9} "
                f"{r['product_states']:8d} {r['seconds']:8.3f}  {flag}"
            )
        else:
            print(
                f"{row['model'][7:47]:40} {r['expected']:9.6f} {'-':>9} {'-':>9} {'-':>8} "
                f"{'-':>8}  "
                f"{r['status']}: {r.get('detail', '')[:60]}"
            )
        results.append(r)
    ok = [r for r in results if r["status"] == "ok"]
    summary = {
        "rows": len(results),
        "checked": len(ok),
        "agree": sum(r["agrees"] for r in ok),
        "mismatch": sum(not r["agrees"] for r in ok),
        "storm_checked": sum(r["storm"] is not None for r in ok),
        "agree_storm": sum(r["agrees_storm"] for r in ok),
        "differs_from_storm": sum(r["storm"] is not None and not r["agrees_storm"] for r in ok),
        "not_ltl": sum(r["status"] == "not LTL" for r in results),
        "errors": sum(r["status"] == "model error" for r in results),
        "total_seconds": sum(r["seconds"] for r in ok),
        "median_seconds": sorted(r["seconds"] for r in ok)[len(ok) // 2] if ok else None,
        "max_seconds": max((r["seconds"] for r in ok), default=None),
    }
    print()
    print(
        "| rows | LTL rows checked | = csv (1e-4) | ≠ csv | = Storm (1e-6) / Storm ran "
        "| ≠ Storm | not LTL | model errors | total s | median s | max s |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    print(
        f"| {summary['rows']} | {summary['checked']} | {summary['agree']} | "
        f"{summary['mismatch']} | {summary['agree_storm']} / {summary['storm_checked']} | "
        f"{summary['differs_from_storm']} | {summary['not_ltl']} | {summary['errors']} | "
        f"{summary['total_seconds']:.1f} | {summary['median_seconds']:.3f} | "
        f"{summary['max_seconds']:.2f} |"
    )
    out = atomic.write_json(args.out, {"summary": summary, "rows": results})
    print(f"wrote {out}")
    return 0 if summary["differs_from_storm"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
