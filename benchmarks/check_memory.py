"""Where `ltlrl check`'s memory goes: peak resident memory per stage, one process per model.

Each model is checked in a fresh child process that runs the command line's own
``check`` (``ltlrl.cli.main``) with the stages below wrapped: before a stage the kernel's
peak-RSS counter is reset (``/proc/self/clear_refs``, value 5) and after it ``VmHWM`` is
read, so each stage's peak is its own, including memory that numba kernels allocate (which
a Python allocation tracer does not see). Nested stages are indented; an outer stage's
peak covers its inner ones. Linux only.

Stages: import (numba, the first kernels), loading (the PRISM explorer, the PL-MDP
arrays, or the grid/DRN loader), translation, the product, and Pmax (accepting MECs;
Prob0/Prob1E; the undecided states' MECs and SCCs; interval iteration).

    python benchmarks/check_memory.py [--models zeroconf.1000-8-false,csma.4-2,...]
                                      [--label before] [--ltlrl-src DIR] [--out FILE]

Models: QVBS names (``../shared/data/qvbs``, the tasks of ``check_vs_storm.py``; ``NAME:K=1``
gives constants) and
``gridN`` (case 2's map refined to N x N, as in ``check_vs_storm.py``). Prints a table per
model and writes JSON to ``benchmarks/results/check_memory.json`` (``--out``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from check_vs_storm import GRID_TASK, QVBS, QVBS_TASKS, grid_files  # noqa: E402

DEFAULT_MODELS = "zeroconf.1000-8-false,csma.4-2,wlan.4-0,grid200"

#: (dotted module, attribute, stage name): wrapped where the caller looks it up; a stage
#: called inside another is indented under it.
STAGES = (
    ("ltlrl.cli", "_load_model", "load"),
    ("ltlrl.models.prism", "build", "PRISM explore"),
    ("ltlrl.models.prism", "_deterministic_plmdp", "PL-MDP arrays"),
    ("ltlrl.automata", "task_automaton", "translate"),
    ("ltlrl.product", "build_product", "product"),
    ("ltlrl.analysis", "max_probability_product", "Pmax"),
    ("ltlrl.analysis.pmax", "mec_decomposition", "accepting MECs"),
    ("ltlrl.analysis.pmax", "max_reachability", "reachability"),
    ("ltlrl.analysis.reachability", "reverse_edges", "reverse edges"),
    ("ltlrl.analysis.reachability", "backward_reachable", "Prob0"),
    ("ltlrl.analysis.reachability", "prob1_max", "Prob1E"),
    ("ltlrl.analysis.reachability", "_bounds", "bounds"),
    ("ltlrl.analysis.kernels", "mec", "kernels.mec"),
    ("ltlrl.analysis.kernels", "interval_iteration", "kernels.interval_iteration"),
)


def _rss_kb(field: str) -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1])
    raise RuntimeError(f"no {field} in /proc/self/status")


def _reset_peak() -> None:
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")


def child_main(argv: list[str]) -> int:
    """Run ``ltlrl check ARGV`` here with the stages wrapped; print one JSON line."""
    import importlib

    t0 = time.perf_counter()
    records: list[dict] = []
    stack: list[int] = []  # peak (kB) of each open stage so far

    def enter() -> int:
        depth = len(stack)
        if stack:
            stack[-1] = max(stack[-1], _rss_kb("VmHWM"))
        stack.append(0)
        _reset_peak()
        return depth

    def leave() -> int:
        peak = max(stack.pop(), _rss_kb("VmHWM"))
        if stack:  # the outer stage's peak covers this one; its counter carries on
            stack[-1] = max(stack[-1], peak)
        return peak

    import ltlrl.cli as cli

    cli_main = cli.main
    records.append(
        {
            "stage": "import",
            "depth": 0,
            "peak_mb": _rss_kb("VmHWM") / 1024,
            "end_mb": _rss_kb("VmRSS") / 1024,
            "seconds": time.perf_counter() - t0,
        }
    )

    def wrapped(fn, name: str):
        def run(*a, **kw):
            rss0 = _rss_kb("VmRSS")
            depth = enter()
            t = time.perf_counter()
            try:
                return fn(*a, **kw)
            finally:
                seconds = time.perf_counter() - t
                peak = leave()
                records.append(
                    {
                        "stage": name,
                        "depth": depth,
                        "start_mb": rss0 / 1024,
                        "peak_mb": peak / 1024,
                        "end_mb": _rss_kb("VmRSS") / 1024,
                        "seconds": seconds,
                    }
                )

        return run

    for mod, attr, name in STAGES:
        module = importlib.import_module(mod)
        setattr(module, attr, wrapped(getattr(module, attr), name))
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        status = cli_main(["check", *argv, "--json", "--quiet"])
    check = json.loads(out.getvalue()) if status == 0 else None
    print(
        json.dumps(
            {
                "status": status,
                "check": check,
                "stages": records,
                "maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                "seconds": time.perf_counter() - t0,
            }
        )
    )
    return 0


def model_args(name: str, tmp: Path) -> list[str]:
    if name.startswith("grid"):
        toml = grid_files(int(name[4:]), tmp)[0]
        return [str(toml), "--ltl", GRID_TASK]
    name, _, constants = name.partition(":")
    task = QVBS_TASKS[name][0]
    extra = ["--const", constants] if constants else []
    return [str(QVBS / name / "model.prism"), "--ltl", task, *extra]


def _order(stages: list[dict]) -> list[dict]:
    """Records in call order: each stage is recorded when it ends, inner ones first."""
    out: list[dict] = []
    pending: list[dict] = []
    for r in stages:
        # the inner stages recorded since the last stage one level up belong to r
        inner = [p for p in pending if p["depth"] > r["depth"]]
        pending = [p for p in pending if p["depth"] <= r["depth"]]
        pending.append({**r, "inner": inner})

    def flat(rs: list[dict]) -> None:
        for r in rs:
            inner = r.pop("inner")
            out.append(r)
            flat(inner)

    flat(pending)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--models", default=DEFAULT_MODELS)
    ap.add_argument("--label", default="")
    ap.add_argument("--ltlrl-src", default=str(ROOT / "src"))
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "check_memory.json"))
    ap.add_argument("--child", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child is not None:
        return child_main(args.child)
    env = {**os.environ, "PYTHONPATH": args.ltlrl_src}
    rows = []
    with tempfile.TemporaryDirectory() as tmpdir:
        for name in args.models.split(","):
            cmd = [sys.executable, __file__, "--child", *model_args(name, Path(tmpdir))]
            proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
            if proc.returncode:
                sys.stderr.write(proc.stderr)
                return 1
            res = json.loads(proc.stdout.strip().splitlines()[-1])
            res["stages"] = _order(res["stages"])
            res["model"] = name
            rows.append(res)
            print(f"\n{name}: peak {res['maxrss_mb']:.0f} MB, {res['seconds']:.2f} s")
            print(f"{'stage':<26} {'start MB':>9} {'peak MB':>8} {'end MB':>8} {'seconds':>8}")
            for r in res["stages"]:
                start = f"{r['start_mb']:9.0f}" if "start_mb" in r else f"{'':9}"
                print(
                    f"{'  ' * r['depth'] + r['stage']:<26} {start} {r['peak_mb']:8.0f} "
                    f"{r['end_mb']:8.0f} {r['seconds']:8.2f}"
                )
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    doc = {
        "label": args.label,
        "date": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, {platform.python_version()}",
        "ltlrl_src": args.ltlrl_src,
        "rows": rows,
    }
    Path(args.out).write_text(json.dumps(doc, indent=1) + "\n")
    print(f"\nwrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
