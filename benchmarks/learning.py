"""Episodes, steps and seconds of Q-learning until the greedy policy is within 1% of Pmax.

For every bundled example (task and τ from the file) and mode (the paper's defaults, and
the same with counterfactual updates), over seeds 0..N-1: learn with ``target=0.99`` (stop
once a checkpoint's exact probability reaches 0.99 · Pmax), checkpoints every
``--check-every`` episodes, the convergence stop off, and an episode cap; a run that hits
the cap has "not reached" the target. Prints median and worst over seeds of the runs
that reached it, and how many did; also the exact probability of the discounted optimum
("reward-optimal P", :func:`ltlrl.analysis.reward_optimal` with the mode's r_F, γ_F).

    PYTHONPATH=src python3 benchmarks/learning.py [--seeds 10] [--max-episodes 20000]
        [--check-every 10] [--models example1,case1,...] [--recipe robust]
        [--out benchmarks/results/learning.json]
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from pathlib import Path

from ltlrl import atomic
from ltlrl.analysis import reward_optimal
from ltlrl.analysis.tasks import task_automaton
from ltlrl.learning import learn
from ltlrl.models import load_model
from ltlrl.product import build_product

ROOT = Path(__file__).resolve().parent.parent
MODELS = {"example1": "example1.json", "case1": "case1.toml", "case2": "case2.toml",
          "case3": "case3.toml", "office": "office.json"}
PAPER = dict(r_f=0.99, gamma_f=0.9999, epsilon="inverse", alpha="inverse", q_init=0.0)


def write_json(path: Path, data) -> None:
    """Write ``data`` as JSON atomically."""
    atomic.write_json(path, data, indent=2)


def modes(recipe: str | None) -> dict[str, dict]:
    """Mode name -> learn() settings (without episodes/seed/target/checkpoints)."""
    if recipe is None:
        return {"paper": dict(PAPER, counterfactual=False),
                "paper+cf": dict(PAPER, counterfactual=True)}
    from ltlrl.learning import RECIPES

    if recipe not in RECIPES:
        raise SystemExit(f"no recipe {recipe!r} in ltlrl.learning.RECIPES "
                         f"(have: {', '.join(RECIPES)})")
    drop = ("episodes", "target", "check_every", "tolerance", "window", "seed")
    settings = {k: v for k, v in RECIPES[recipe].items() if k not in drop}
    return {recipe: settings}


def _stat(values, fn):
    return fn(values) if values else None


def _fmt(x, spec=",.0f"):
    return "-" if x is None else format(x, spec)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10, help="seeds 0..N-1 (default 10)")
    ap.add_argument("--max-episodes", type=int, default=20_000, help="episode cap per run")
    ap.add_argument("--check-every", type=int, default=10)
    ap.add_argument("--target", type=float, default=0.99)
    ap.add_argument("--models", default=",".join(MODELS))
    ap.add_argument("--recipe", default=None,
                    help="use ltlrl.learning.RECIPES[NAME] (e.g. robust) as the only mode")
    ap.add_argument("--out", default=None,
                    help="default benchmarks/results/learning.json (learning-RECIPE.json)")
    args = ap.parse_args(argv)
    out = Path(args.out) if args.out else ROOT / "benchmarks/results" / (
        "learning.json" if args.recipe is None else f"learning-{args.recipe}.json")

    mode_settings = modes(args.recipe)
    names = [m.strip() for m in args.models.split(",") if m.strip()]
    results = []
    t_all = time.perf_counter()
    for name in names:
        model = load_model(ROOT / "examples" / MODELS[name])
        aut = task_automaton(model.task)
        product = build_product(model, aut)
        for mode, settings in mode_settings.items():
            ro = reward_optimal(product, r_f=settings["r_f"],
                                gamma_f=min(settings["gamma_f"], 1 - 1e-12))
            runs = []
            for seed in range(args.seeds):
                r = learn(model, aut, episodes=args.max_episodes, seed=seed,
                          check_every=args.check_every, target=args.target, tolerance=0.0,
                          verify=True, **settings)
                reached = r.stop_reason == "verified"
                runs.append({"seed": seed, "reached": reached, "stop_reason": r.stop_reason,
                             "episodes": r.episodes, "steps": r.steps, "seconds": r.seconds,
                             "kernel_seconds": r.kernel_seconds,
                             "compile_seconds": r.compile_seconds,
                             "best_probability": r.best_probability,
                             "best_episode": r.best_episode,
                             "final_probability": r.policy_probability})
                pmax = r.pmax
            ok = [x for x in runs if x["reached"]]
            summ = {"model": name, "mode": mode, "settings": settings, "tau": model.horizon,
                    "pmax": pmax, "reward_optimal_probability": ro.probability,
                    "seeds": args.seeds, "reached": len(ok),
                    "best_probability_max": max(x["best_probability"] or 0.0 for x in runs)}
            for key in ("episodes", "steps", "seconds"):
                vals = [x[key] for x in ok]
                summ[f"{key}_median"] = _stat(vals, statistics.median)
                summ[f"{key}_worst"] = _stat(vals, max)
            summ["runs"] = runs
            results.append(summ)
            print(f"  [{time.perf_counter() - t_all:6.1f} s] {name} {mode}: "
                  f"{len(ok)}/{args.seeds} reached", flush=True)

    print()
    print(f"target {args.target} * Pmax, checkpoint every {args.check_every} episodes, "
          f"cap {args.max_episodes:,} episodes, seeds 0..{args.seeds - 1}; median / worst "
          "over the seeds that reached the target")
    head = (f"{'model':<9}{'mode':<10}{'Pmax':>7}{'rew-opt P':>10}{'reached':>9}"
            f"{'episodes med/worst':>21}{'steps med/worst':>25}{'seconds med/worst':>20}"
            f"{'best P':>8}")
    print(head)
    print("-" * len(head))
    for s in results:
        ep = f"{_fmt(s['episodes_median'])}/{_fmt(s['episodes_worst'])}"
        st = f"{_fmt(s['steps_median'])}/{_fmt(s['steps_worst'])}"
        sec = f"{_fmt(s['seconds_median'], '.2f')}/{_fmt(s['seconds_worst'], '.2f')}"
        print(f"{s['model']:<9}{s['mode']:<10}{s['pmax']:>7.4f}"
              f"{s['reward_optimal_probability']:>10.4f}"
              f"{str(s['reached']) + '/' + str(s['seeds']):>9}{ep:>21}{st:>25}{sec:>20}"
              f"{s['best_probability_max']:>8.4f}")
    not_reached = [f"{s['model']}/{s['mode']}" for s in results if s["reached"] < s["seeds"]]
    if not_reached:
        print(f"not reached within {args.max_episodes:,} episodes by some seed: "
              + ", ".join(not_reached))
    print(f"total {time.perf_counter() - t_all:.1f} s")

    write_json(out, {
        "benchmark": "learning", "target": args.target, "check_every": args.check_every,
        "max_episodes": args.max_episodes, "seeds": args.seeds, "recipe": args.recipe,
        "python": platform.python_version(), "machine": platform.machine(),
        "note": "median/worst over seeds that reached the target; others hit the cap",
        "results": results,
    })
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
