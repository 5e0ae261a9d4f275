"""Among maximum-probability policies, how quick are the learned ones? (cases 2 and 3)

For each recipe and seed, learn model-free (``verify=False``), then, on the exact model:
the policy's satisfaction probability and the share of 200 simulated runs that visit a
cell surely carrying every base within τ steps, beside the exact optimal strategy's (the
fast strategy of :func:`ltlrl.analysis.max_probability`). Prints a table, writes JSON.

    python3 benchmarks/quickness.py [--recipes model-based,robust] [--seeds 5]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import ltlrl  # noqa: E402
from ltlrl import atomic  # noqa: E402
from ltlrl.analysis import max_probability  # noqa: E402
from ltlrl.product import build_product  # noqa: E402
from ltlrl.reports.reproduce import _all_bases_within  # noqa: E402
from ltlrl.verify import policy_probability_of_rows  # noqa: E402

RUNS = 200


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--recipes", default="model-based,robust")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--out", default=str(ROOT / "benchmarks/results/quickness.json"))
    args = ap.parse_args(argv)
    rows = []
    print(
        f"{'case':<6} {'recipe':<12} {'seed':>4} {'P(policy)':>9} {'all bases in τ':>15} "
        f"{'optimal':>8}"
    )
    for case in ("case2", "case3"):
        model = ltlrl.load_model(ROOT / "examples" / f"{case}.toml")
        exact = max_probability(model, model.task)
        opt = _all_bases_within(model, exact.product, exact.strategy, model.horizon, RUNS, 0)
        for recipe in args.recipes.split(","):
            for seed in range(args.seeds):
                r = ltlrl.learn(model, recipe=recipe, seed=seed, verify=False)
                product = build_product(model, r.spec.automaton)
                policy = r.spec.product_policy(product, r.policy)
                p = policy_probability_of_rows(r.spec, product, r.policy)
                share = _all_bases_within(model, product, policy, model.horizon, RUNS, 0)
                rows.append(
                    {
                        "case": case,
                        "recipe": recipe,
                        "seed": seed,
                        "probability": p,
                        "all_bases_within_tau": share,
                        "optimal": opt,
                    }
                )
                print(
                    f"{case:<6} {recipe:<12} {seed:>4} {p:>9.4f} {share:>15.0%} {opt:>8.0%}",
                    flush=True,
                )
    atomic.write_text(
        Path(args.out), json.dumps({"benchmark": "quickness", "runs": rows}, indent=1)
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
