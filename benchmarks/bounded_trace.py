"""How a bounded run gets there: its estimate and bounds against samples, model-free.

Learns case 2's task on its map refined to ``side`` × ``side`` (τ = 100 · side / 5) with
the ``bounded`` recipe and the model as a simulator only (``verify=False``), and records,
through the progress callback, each time the learner reports a new bound computation:
its samples, episodes, the point estimate's Pmax and the certified bounds. Prints the rows
and the first sample count at which the estimate reaches Pmax, and writes JSON.

    python3 benchmarks/bounded_trace.py [--side 100] [--seconds 60] [--seed 0]
        [--out benchmarks/results/bounded_trace.json]
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import ltlrl  # noqa: E402
from ltlrl import atomic  # noqa: E402
from ltlrl.learning.loop import Progress  # noqa: E402
from ltlrl.models import load_grid_toml  # noqa: E402

_DETAIL = re.compile(r"bounds \[([0-9.]+), ([0-9.]+)\] after (\d+) checks")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--side", type=int, default=100, help="map side (a multiple of 5)")
    ap.add_argument("--seconds", type=float, default=60.0, help="wall-time cap")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "bounded_trace.json"))
    args = ap.parse_args(argv)
    k = args.side // 5
    model = load_grid_toml(ROOT / "examples" / "case2.toml", refine=k)
    rows: list[dict] = []

    def watch(p: Progress) -> bool:
        m = _DETAIL.search(p.detail or "")
        if m and (not rows or int(m.group(3)) != rows[-1]["checks"]):
            rows.append(
                {
                    "checks": int(m.group(3)),
                    "samples": int(p.steps),
                    "episodes": int(p.episode),
                    "estimate": float(p.value) if p.value is not None else None,
                    "lower": float(m.group(1)),
                    "upper": float(m.group(2)),
                    "seconds": round(float(p.seconds), 2),
                }
            )
            r = rows[-1]
            print(
                f"{r['seconds']:7.1f} s {r['samples']:>12,} samples {r['episodes']:>9,} episodes "
                f"estimate {r['estimate']:.4f}  bounds [{r['lower']:.4f}, {r['upper']:.4f}]",
                flush=True,
            )
        return p.seconds > args.seconds

    t0 = time.perf_counter()
    result = ltlrl.learn(
        model, recipe="bounded", seed=args.seed, verify=False, steps=100 * k, callback=watch
    )
    reached = next((r["samples"] for r in rows if (r["estimate"] or 0) >= 1 - 1e-9), None)
    print(f"estimate reaches Pmax = 1 first seen at {reached} samples (callback granularity)")
    out = {
        "benchmark": "bounded_trace",
        "command": " ".join([Path(sys.argv[0]).name, *(argv or sys.argv[1:])]),
        "side": args.side,
        "seed": args.seed,
        "rows": rows,
        "first_estimate_one_samples": reached,
        "samples": int(result.steps),
        "seconds": time.perf_counter() - t0,
        "stop_reason": result.stop_reason,
    }
    atomic.write_json(Path(args.out), out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
