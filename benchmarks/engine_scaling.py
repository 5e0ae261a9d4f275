"""The exact-analysis engine per phase, on growing grids and on QVBS models, with Storm.

For each model: the product the check runs on (without the frontier: it decides Pmax),
its states and transitions, seconds per phase (translate, product, MECs, Prob0/Prob1E
with the undecided states' MECs and SCCs, interval iteration), equivalent sweeps of the
interval iteration and milliseconds per sweep, seconds per million product transitions
(translate to Pmax), and the width of the sound bounds. Storm (stormpy, in this process,
single thread, default engine and its sound interval iteration) computes the same Pmax
on the same model: PRISM file for the QVBS models, the (state, label) MDP built directly
in memory for the grids (tests/storm_oracle.py). Loading is timed but is not the
engine's (PRISM through stormpy, grid TOML).

    python benchmarks/engine_scaling.py [--sides 25,80,260,800] [--models consensus.4-4,...]
        [--storm-max-side 260] [--precision 1e-6]

Prints a table and writes benchmarks/results/engine_scaling.json.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from ltlrl import atomic  # noqa: E402
from ltlrl.analysis import max_probability_product  # noqa: E402
from ltlrl.automata import task_automaton  # noqa: E402
from ltlrl.logic import parse  # noqa: E402
from ltlrl.models import load_grid_toml, load_model  # noqa: E402
from ltlrl.product import build_product  # noqa: E402

QVBS = ROOT.parent / "shared" / "data" / "qvbs"
GRID_TASK = "G F Base1 & G F Base2 & G F Base3 & G !Obs"
#: model folder -> (LTL task for ltlrl, the same property for Storm's PRISM labels)
QVBS_TASKS = {
    "consensus.4-4": ("F (finished & !agree)", 'F ("finished" & !"agree")'),
    "wlan.4-0": ("F target", 'F "target"'),
    "csma.4-2": (
        "!collision_max_backoff U all_delivered",
        '!"collision_max_backoff" U "all_delivered"',
    ),
    "zeroconf.1000-8-false": ("F target", 'F "target"'),
}


def engine(model, task: str, precision: float) -> dict:
    """ltlrl's phases on ``model`` (already loaded)."""
    t0 = time.perf_counter()
    aut = task_automaton(parse(task))
    t1 = time.perf_counter()
    product = build_product(model, aut, frontier=False)
    t2 = time.perf_counter()
    res = max_probability_product(product, precision=precision, strategy=False)
    t3 = time.perf_counter()
    ph = res.phases
    E = product.num_transitions
    sweeps = float(res.reach.sweeps)
    return {
        "product_states": int(product.num_states),
        "product_transitions": int(E),
        "translate_s": t1 - t0,
        "product_s": t2 - t1,
        "mec_s": ph["mec"],
        "prob01_s": ph["prob01"],
        "mec_maybe_s": ph["mec_maybe"],
        "vi_s": ph["vi"],
        "pmax_s": t3 - t2,
        "engine_s": t3 - t0,
        "sweeps": sweeps,
        "max_sweeps_in_scc": int(res.reach.max_sweeps_in_scc),
        "ms_per_sweep": 1e3 * ph["vi"] / sweeps if sweeps >= 1 else None,
        "s_per_mtrans": (t3 - t0) / (E / 1e6),
        "pmax": res.pmax,
        "pmax_lower": res.pmax_lower,
        "pmax_upper": res.pmax_upper,
        "width": res.pmax_upper - res.pmax_lower,
    }


def storm_prism(path: Path, prop: str) -> dict:
    import stormpy

    out = {}
    t0 = time.perf_counter()
    program = stormpy.parse_prism_program(str(path))
    props = stormpy.parse_properties(f"Pmax=? [ {prop} ]", program)
    built = stormpy.build_model(program, props)
    t1 = time.perf_counter()
    out["storm_build_s"] = t1 - t0
    out["storm_states"] = built.nr_states
    res = stormpy.model_checking(built, props[0])
    t2 = time.perf_counter()
    out["storm_pmax"] = res.get_value(built.initial_states[0])
    out["storm_check_s"] = t2 - t1
    env = stormpy.environments.sound()
    t3 = time.perf_counter()
    res = stormpy.model_checking(built, props[0], environment=env)
    out["storm_sound_check_s"] = time.perf_counter() - t3
    out["storm_sound_pmax"] = res.get_value(built.initial_states[0])
    return out


def storm_grid(model, task: str) -> dict:
    from tests import storm_oracle

    t0 = time.perf_counter()
    value = storm_oracle.storm_pmax(model, task)
    return {"storm_pmax": value, "storm_check_s": time.perf_counter() - t0}


def _row_text(name: str, r: dict) -> str:
    mps = f"{r['ms_per_sweep']:.3f}" if r.get("ms_per_sweep") else "-"
    storm = ""
    if "storm_pmax" in r:
        rel = abs(r["storm_pmax"] - r["pmax"]) / max(abs(r["storm_pmax"]), 1e-300)
        storm = f" {r.get('storm_build_s', float('nan')):7.2f} {r['storm_check_s']:7.2f} {rel:8.1e}"
    return (
        f"{name:>22} {r['product_states']:>9} {r['product_transitions']:>10} "
        f"{r['load_s']:6.2f} {r['translate_s']:5.2f} {r['product_s']:6.2f} {r['mec_s']:5.2f} "
        f"{r['prob01_s'] + r['mec_maybe_s']:5.2f} {r['vi_s']:6.2f} {r['sweeps']:8.1f} {mps:>7} "
        f"{r['s_per_mtrans']:6.3f} {r['width']:8.1e} {r['pmax']:.8g}{storm}"
    )


HEADER = (
    f"{'model':>22} {'states':>9} {'trans':>10} {'load':>6} {'trans':>5} {'prod':>6} "
    f"{'MEC':>5} {'p01':>5} {'VI':>6} {'sweeps':>8} {'ms/sw':>7} {'s/Mtr':>6} {'width':>8} "
    f"pmax  [Storm build, check, rel. diff]"
)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sides", default="25,80,260,800", help="grid sides (multiples of 5)")
    ap.add_argument("--models", default="consensus.4-4,wlan.4-0,csma.4-2")
    ap.add_argument("--storm-max-side", type=int, default=260)
    ap.add_argument("--no-storm", action="store_true")
    ap.add_argument("--precision", type=float, default=1e-6)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "engine_scaling.json"))
    args = ap.parse_args(argv)
    rows = []
    print(HEADER, flush=True)
    out = Path(args.out)
    # Warm up: numba's compiled kernels load from its cache once per process (~1 s on this
    # machine; reported apart); the rows time the engine, not that. The grid task's
    # values are all 0 or 1, so a small random model with undecided states warms the
    # interval iteration too.
    from tests.random_models import random_plmdp

    t0 = time.perf_counter()
    engine(load_grid_toml(ROOT / "examples" / "case2.toml", refine=1), GRID_TASK, 1e-6)
    rng = np.random.default_rng(0)
    for _ in range(100):
        if engine(random_plmdp(rng, props=("a", "b")), "G F a & F b", 1e-6)["sweeps"] > 0:
            break
    print(f"(kernels loaded from numba's cache in {time.perf_counter() - t0:.2f} s)")

    def emit(name, row):
        rows.append({"model": name, **row})
        print(_row_text(name, row), flush=True)
        atomic.write_json(out, {"precision": args.precision, "rows": rows})

    for side in (int(x) for x in args.sides.split(",") if x):
        t0 = time.perf_counter()
        model = load_grid_toml(ROOT / "examples" / "case2.toml", refine=side // 5)
        row = {"load_s": time.perf_counter() - t0, "mdp_states": model.num_states}
        row.update(engine(model, GRID_TASK, args.precision))
        if not args.no_storm and side <= args.storm_max_side:
            row.update(storm_grid(model, GRID_TASK))
        emit(f"grid {side}x{side}", row)
        del model
    for name in (x for x in args.models.split(",") if x):
        task, prop = QVBS_TASKS[name]
        path = QVBS / name / "model.prism"
        t0 = time.perf_counter()
        model = load_model(str(path))
        row = {"load_s": time.perf_counter() - t0, "mdp_states": model.num_states}
        row.update(engine(model, task, args.precision))
        del model
        if not args.no_storm:
            row.update(storm_prism(path, prop))
        emit(name, row)
    per = [r["s_per_mtrans"] for r in rows if r["model"].startswith("grid")]
    if len(per) > 1:
        print(f"grid seconds per million transitions: max/min = {max(per) / min(per):.2f}")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    sys.exit(main())
