"""A seeded suite of learning tasks nobody tuned for, and a model-free scorer of learners.

:func:`generate` builds, deterministically from a seed, random grid worlds (5 x 5 to
12 x 12, slip, obstacles, hazards ``u`` and uncertain goal labels) and random sparse
PL-MDPs (10-60 states, 2-4 actions), each paired with one of the task families in
:data:`FAMILIES`; it adds the bundled examples (their own task and τ) and the Mungojerrie
pairs that ltlrl loads and translates (product <= 20,000 states). Every task keeps its
exact Pmax; tasks with Pmax = 0 are dropped.

The origin ``stress`` (opt-in: only with ``--origin stress`` or ``--family`` naming one of
its families, so the default selection and every existing task's name, order and seed
stay as they were) holds the families of :mod:`stress_tasks`, one per cause of issue 20:
``small-prob`` (outcomes of 0.01-0.05 on the route that matters), ``rare-label`` (goal
labels of 0.02-0.1), ``large-grid`` (15 x 15 to 30 x 30, 3-4 goals), ``many-actions``
(12-20 per state), ``sparse-large`` (200-2000 states), ``near-tie`` (two routes 1.1-2 %
apart), ``lock`` (combination locks) and ``noisy-props`` (4-6 irrelevant propositions
of probability 0.5 on every cell), :data:`STRESS_PER_FAMILY` tasks each, drawn until
Pmax > 0 and the product has at most 20,000 states. Every task records the smallest
non-zero probabilities of its model (:func:`probability_floor`): over transitions and
labels as the model has them (the engine's ``true_p_min``), with labels projected onto
the task's atoms, and over joint outcomes (next state, projected label) of a choice,
what a learner whose outcomes are those pairs needs p_min to bound.

The runner learns every task with every recipe and seed under the model-free protocol
(``verify=False``, no ``target``: nothing reads p_S or p_L during learning), then scores
the returned greedy policy exactly, through the sweep engine (:mod:`ltlrl.sweep`: one
record per run in a resumable folder, so a rerun skips the runs done; worker processes
or Ray). A run succeeds when its exact probability is >= 0.99 · Pmax. Prints one table
per recipe (overall, per origin, per family) and the failing (task, seed) pairs; writes
every run record and the summary as JSON (atomically, also while running, so an
interrupted run keeps what it did).

    python3 benchmarks/suite.py [--recipes bounded,model-based] [--seeds 5] [--jobs N]
        [--ray ADDRESS] [--sweep-dir DIR] [--force] [--retry-failed] [--limit N]
        [--family F ...] [--origin O ...] [--suite-seed 0] [--list]
        [--out benchmarks/results/suite.json]

    python3 benchmarks/suite.py --origin stress --list
    python3 benchmarks/suite.py --recipes model-based,bounded --origin stress --seeds 3 \
        --max-seconds 60 --out benchmarks/results/stress_v1.json
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import platform
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ltlrl import atomic
from ltlrl.analysis import max_probability, max_probability_product, task_product
from ltlrl.errors import LtlrlError
from ltlrl.logic import parse
from ltlrl.models import PLMDP, ModelError, load_model
from ltlrl.models.builder import build_plmdp
from ltlrl.models.grid import grid_from_dict
from ltlrl.reports.sweep_figure import summary_figure
from ltlrl.sweep import SUCCESS_RATIO, Cell, run_sweep
from stress_tasks import STRESS_FAMILIES, label_dists

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
MUNGOJERRIE = ROOT.parent / "shared" / "data" / "mungojerrie"
ORIGINS = ("grid", "random", "bundled", "mungojerrie", "stress")
VALUE_TOLERANCE = 0.05
MAX_PRODUCT_STATES = 20_000
MJ_STATE_BOUND = 200_000  # skip PRISM files whose variable ranges allow more states
DEFAULT_TAU = 100
GRIDS_PER_FAMILY = 6
RANDOMS_PER_FAMILY = 4
STRESS_PER_FAMILY = 4
WALL_SHARE = 0.35  # grids (with hazards) split by a wall with one risky door
TRAP_SHARE = 0.5  # random PL-MDPs with absorbing trap states
ATTEMPTS = 25  # redraws of a generated model until its Pmax > 0

#: Task families of the generated models: name -> LTL (Spot syntax) over a, b, c, u
#: (``u`` a hazard, the others goals; each model labels exactly the atoms of its task).
FAMILIES: dict[str, str] = {
    "gf2-safe": "G F a & G F b & G !u",
    "fg-safe": "F G a & G !u",
    "until-persist": "(!u U a) & F G !u",
    "sequence": "F(a & F(b & F c)) & G !u",
    "reach2-safe": "F a & F b & G !u",
    "response": "G(a -> F b) & G F a & G !u",
    "response-gf": "G(a -> F b) & G F c",
    "gf-or": "(G F a | G F b) & G !u",
    "safe-reach": "G !u & F a",
    "safe-recur": "G !u & G F a",
    "alternate": "G F a & G F b & G(a -> X(!a U b)) & G !u",
    "supply": "G F a & G F b & G(c -> X(!c U (a | b))) & G !u",
    "gf2-persist": "G F a & G F b & F G !u",
}
#: Atoms that need at least one cell/state where they hold surely (F G a needs it).
CERTAIN = {"fg-safe": ("a",)}


@dataclass(frozen=True)
class Task:
    """One learning task: a model with its horizon set, an LTL task and its exact Pmax."""

    name: str
    family: str
    origin: str  # one of ORIGINS
    model: PLMDP
    task: str
    pmax: float
    product_states: int = 0


# -- generation ---------------------------------------------------------------------------
def _atoms(formula: str) -> tuple[str, ...]:
    return parse(formula).atoms()


def _pmax(model: PLMDP, formula: str) -> tuple[float, int]:
    res = max_probability(model, formula)
    return float(res.pmax), int(res.product.num_states)


def _prob(rng: np.random.Generator, lo: float, hi: float) -> float:
    return round(float(rng.uniform(lo, hi)), 3)


def _hazard_prob(rng: np.random.Generator) -> float:
    """Log-uniform in [0.01, 1]."""
    return round(float(10.0 ** rng.uniform(-2.0, 0.0)), 3)


def grid_doc(rng: np.random.Generator, family: str, name: str) -> dict[str, Any]:
    """A random grid world (the TOML dict of :func:`ltlrl.models.grid.grid_from_dict`)."""
    atoms = _atoms(FAMILIES[family])
    rows, cols = (int(x) for x in rng.integers(5, 13, size=2))
    wall: list[tuple[int, int]] = []
    door = None
    if "u" in atoms and rng.random() < WALL_SHARE:  # a wall whose one door is risky
        if rng.random() < 0.5:
            r = int(rng.integers(2, rows - 2))
            wall = [(r, c) for c in range(cols)]
        else:
            c = int(rng.integers(2, cols - 2))
            wall = [(r, c) for r in range(rows)]
        door = wall.pop(int(rng.integers(len(wall))))
    cells = [
        (r, c) for r in range(rows) for c in range(cols) if (r, c) not in wall and (r, c) != door
    ]
    order = [cells[i] for i in rng.permutation(len(cells))]
    n_obs = int(rng.integers(0, rows * cols // 12 + 1))
    obstacles, free = wall + order[:n_obs], order[n_obs:]
    start, free = free[0], free[1:]
    labels: list[dict[str, Any]] = []
    goal_cells: list[tuple[int, int]] = []
    for atom in (a for a in atoms if a != "u"):
        k = int(rng.integers(1, 4))
        for j, cell in enumerate(free[:k]):
            sure = (j == 0 and atom in CERTAIN.get(family, ())) or rng.random() < 0.3
            labels.append(
                {"cell": list(cell), "props": {atom: 1.0 if sure else _prob(rng, 0.5, 1.0)}}
            )
            goal_cells.append(cell)
        free = free[k:]
    if "u" in atoms:
        for cell in free[: int(rng.integers(1, max(2, rows * cols // 10) + 1))]:
            labels.append({"cell": list(cell), "props": {"u": _hazard_prob(rng)}})
        if goal_cells and rng.random() < 0.25:  # a goal that is itself risky
            cell = goal_cells[int(rng.integers(len(goal_cells)))]
            labels.append({"cell": list(cell), "props": {"u": _prob(rng, 0.01, 0.1)}})
        if door is not None:
            labels.append({"cell": list(door), "props": {"u": _prob(rng, 0.01, 0.2)}})
    return {
        "name": name,
        "rows": rows,
        "cols": cols,
        "start": list(start),
        "slip": _prob(rng, 0.05, 0.3),
        "obstacles": [list(c) for c in obstacles],
        "label": labels,
        "horizon": max(DEFAULT_TAU, 10 * (rows + cols)),
        "task": FAMILIES[family],
    }


def random_plmdp(rng: np.random.Generator, family: str, name: str) -> PLMDP:
    """A random sparse PL-MDP: 10-60 states, 2-4 of 4 actions per state, 1-3 successors
    per action; the first action of every state may follow one Hamiltonian cycle (so every
    state reaches every other), some actions stay put surely; goal atoms on 1-4 states
    (probability 0.5-1), hazards ``u`` on 5-10 % of the states; in half of the models up
    to 10 % of the states are absorbing traps (no label, every action stays)."""
    atoms = _atoms(FAMILIES[family])
    n = int(rng.integers(10, 61))
    order = [int(s) for s in rng.permutation(n)]
    initial, rest = order[0], order[1:]
    n_traps = int(rng.integers(1, n // 10 + 1)) if rng.random() < TRAP_SHARE else 0
    traps, rest = set(rest[len(rest) - n_traps :]), rest[: len(rest) - n_traps]
    hazards = rest[len(rest) - max(1, int(round(n * rng.uniform(0.05, 0.1)))) :]
    goals = rest[: len(rest) // 2]
    cycle = rng.permutation(n)
    after = np.empty(n, dtype=np.int64)
    after[cycle] = np.roll(cycle, -1)
    actions = ("a0", "a1", "a2", "a3")
    choices: list[list[tuple[int, dict[int, float]]]] = []
    for s in range(n):
        acts = sorted(int(a) for a in rng.choice(4, size=int(rng.integers(2, 5)), replace=False))
        state_choices = []
        for j, a in enumerate(acts):
            m = int(rng.integers(1, 4))
            succ = [int(t) for t in rng.choice(n, size=m, replace=False)]
            if j == 0 and int(after[s]) not in succ:
                succ[0] = int(after[s])
            if s in traps or (j == len(acts) - 1 and rng.random() < 0.25):
                succ, m = [s], 1
            probs = rng.dirichlet(np.ones(m))
            state_choices.append((a, {t: float(p) for t, p in zip(succ, probs)}))
        choices.append(state_choices)
    props = tuple(sorted(atoms))
    holds: list[dict[str, float]] = [{} for _ in range(n)]
    for atom in props:
        if atom == "u":
            for s in hazards:
                holds[s]["u"] = _hazard_prob(rng)
            continue
        for j, s in enumerate(
            rng.choice(goals, size=min(len(goals), int(rng.integers(1, 5))), replace=False)
        ):
            s = int(s)
            sure = (j == 0 and atom in CERTAIN.get(family, ())) or rng.random() < 0.3
            holds[s][atom] = 1.0 if sure else _prob(rng, 0.5, 1.0)
            if j == 0 and atom in CERTAIN.get(family, ()):  # somewhere to stay for F G
                a = choices[s][-1][0]
                choices[s][-1] = (a, {s: 1.0})
    labels = label_dists(holds, props)
    model = build_plmdp(
        [f"s{i}" for i in range(n)],
        actions,
        initial,
        choices,
        props,
        labels,
        task=FAMILIES[family],
        horizon=DEFAULT_TAU,
        name=name,
    )
    model.validate()
    return model


def _generated(
    seed: int, origin: str, per_family: int, make: Callable[[np.random.Generator, str, str], PLMDP]
) -> list[Task]:
    """``per_family`` tasks with Pmax > 0 per family; each (family, index) its own stream."""
    out = []
    for f, family in enumerate(FAMILIES):
        for i in range(per_family):
            name = f"{origin}/{family}/{i}"
            rng = np.random.default_rng([seed, ORIGINS.index(origin), f, i])
            for _ in range(ATTEMPTS):
                model = make(rng, family, name)
                pmax, size = _pmax(model, FAMILIES[family])
                if pmax > 0:
                    out.append(Task(name, family, origin, model, FAMILIES[family], pmax, size))
                    break
            else:
                print(f"  {name}: Pmax = 0 in {ATTEMPTS} draws, left out", file=sys.stderr)
    return out


def _grid_model(rng: np.random.Generator, family: str, name: str) -> PLMDP:
    return grid_from_dict(grid_doc(rng, family, name), src=name, default_name=name)


def _with_horizon(model: PLMDP) -> PLMDP:
    return model if model.horizon else dataclasses.replace(model, horizon=DEFAULT_TAU)


def bundled_tasks() -> list[Task]:
    """The bundled examples with their own task and τ."""
    out = []
    for path in sorted([*EXAMPLES.glob("*.toml"), *EXAMPLES.glob("*.json")]):
        model = _with_horizon(load_model(path))
        if model.task is None:
            continue
        pmax, size = _pmax(model, model.task)
        if pmax > 0:
            out.append(
                Task(f"bundled/{path.stem}", "bundled", "bundled", model, model.task, pmax, size)
            )
    return out


def _prism_state_bound(path: Path) -> int | None:
    """Product of the variable ranges of a PRISM file (an upper bound on its states)."""
    try:
        import stormpy

        stormpy.developer.set_log_level(stormpy.developer.LogLevel.OFF)
        prog = stormpy.parse_prism_program(str(path), prism_compatibility=True)
        bound = 1
        for module in prog.modules:
            for v in module.integer_variables:
                bound *= (
                    v.upper_bound_expression.evaluate_as_int()
                    - v.lower_bound_expression.evaluate_as_int()
                    + 1
                )
            bound *= 2 ** len(module.boolean_variables)
        return bound
    except Exception:  # undefined constants, no stormpy, ...: let the loader decide
        return None


def mungojerrie_tasks(suite: Path = MUNGOJERRIE) -> list[Task]:
    """Mungojerrie pairs that load, translate, have a product <= 20,000 states, Pmax > 0."""
    csv_path = suite / "benchmarks.csv"
    if not csv_path.is_file():
        return []
    with open(csv_path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    models: dict[str, PLMDP | None] = {}
    out = []
    for i, row in enumerate(rows):
        path = suite / row["model"]
        if row["model"] not in models:
            bound = _prism_state_bound(path)
            model = None
            if bound is None or bound <= MJ_STATE_BOUND:
                try:
                    model = _with_horizon(load_model(path))
                except ModelError:
                    pass
            models[row["model"]] = model
        model = models[row["model"]]
        if model is None:
            continue
        try:
            atoms = _atoms(row["property"])
            if any(a not in model.props for a in atoms):
                continue
            product = task_product(model, row["property"])
        except Exception:  # not LTL, or not translatable by ltlrl
            continue
        if product.num_states > MAX_PRODUCT_STATES:
            continue
        pmax = float(max_probability_product(product).pmax)
        if pmax > 0:
            out.append(
                Task(
                    f"mungojerrie/{path.stem}/{i}",
                    "mungojerrie",
                    "mungojerrie",
                    model,
                    row["property"],
                    pmax,
                    int(product.num_states),
                )
            )
    return out


def stress_tasks(
    seed: int, per_family: int = STRESS_PER_FAMILY, families: Sequence[str] | None = None
) -> list[Task]:
    """``per_family`` tasks of each stress family (all, or those named), each (family,
    index) its own stream: drawn until Pmax > 0 and the product has at most
    :data:`MAX_PRODUCT_STATES` states."""
    out = []
    for f, (family, spec) in enumerate(STRESS_FAMILIES.items()):
        if families is not None and family not in families:
            continue
        for i in range(per_family):
            name = f"stress/{family}/{i}"
            formula = spec.tasks[i % len(spec.tasks)]
            rng = np.random.default_rng([seed, ORIGINS.index("stress"), f, i])
            for _ in range(ATTEMPTS):
                model = spec.make(rng, formula, name)
                product = task_product(model, formula)
                if product.num_states > MAX_PRODUCT_STATES:
                    continue
                pmax = float(max_probability_product(product).pmax)
                if pmax > 0:
                    task = Task(name, family, "stress", model, formula, pmax, product.num_states)
                    out.append(task)
                    break
            else:
                print(f"  {name}: no draw in {ATTEMPTS} with Pmax > 0, left out", file=sys.stderr)
    return out


def generate(seed: int = 0, stress: bool | Sequence[str] = False) -> list[Task]:
    """The whole suite, deterministic given ``seed``: grids, random PL-MDPs, bundled
    examples, Mungojerrie pairs (in that order), then the stress tasks if ``stress``
    (True: every stress family; a list: those families)."""
    return [
        *_generated(seed, "grid", GRIDS_PER_FAMILY, _grid_model),
        *_generated(seed, "random", RANDOMS_PER_FAMILY, random_plmdp),
        *bundled_tasks(),
        *mungojerrie_tasks(),
        *(stress_tasks(seed, families=None if stress is True else stress) if stress else ()),
    ]


def probability_floor(task: Task) -> dict[str, float]:
    """The smallest non-zero probabilities of the task's model: ``model``
    over its transitions and labels as they are (what the sweep engine records as
    ``true_p_min``), ``task`` with labels projected onto the task's atoms (irrelevant
    propositions summed out), ``joint`` over the outcomes (s', projected label) of every
    choice, p_S(s'|c) p_L(l|s')."""
    m = task.model
    keep = sum(1 << i for i, p in enumerate(m.props) if p in _atoms(task.task))
    owner = np.repeat(np.arange(m.num_states), np.diff(m.label_ptr))
    proj = np.unique(np.stack([owner, m.label_set & keep]), axis=1, return_inverse=True)[1]
    proj_prob = np.bincount(proj.ravel(), weights=m.label_prob)
    proj_owner = np.zeros(len(proj_prob), dtype=np.int64)
    proj_owner[proj.ravel()] = owner
    least = np.full(m.num_states, np.inf)  # per state, its least projected label
    np.minimum.at(least, proj_owner, proj_prob)
    trans = m.trans_prob[m.trans_prob > 0]
    return {
        "model": float(min(trans.min(), m.label_prob[m.label_prob > 0].min())),
        "task": float(min(trans.min(), proj_prob[proj_prob > 0].min())),
        "joint": float((m.trans_prob * least[m.trans_next])[m.trans_prob > 0].min()),
    }


# -- running and scoring ------------------------------------------------------------------
def recipe_settings(name: str) -> dict:
    """The settings of a recipe, JSON-ready (KeyError for an unknown name)."""
    import dataclasses

    from ltlrl.learning import RECIPES

    return dataclasses.asdict(RECIPES[name])


def cells(
    tasks: Sequence[Task], recipes: Sequence[str], seeds: int, max_seconds: float | None = None
) -> list[Cell]:
    """The sweep cells of the suite: every task with every recipe and seed (recipe by
    recipe), the task's name as the model's name (the models are passed in memory)."""
    return [
        Cell.make(
            t.name,
            t.task,
            recipe,
            seed,
            tags={"family": t.family, "origin": t.origin},
            max_seconds=max_seconds,
        )
        for recipe in recipes
        for t in tasks
        for seed in range(seeds)
    ]


def run_record(rec: dict, task: Task) -> dict:
    """The suite's run record of an engine record (:func:`ltlrl.sweep.run_cell`: learned
    model-free, the policy scored exactly; ``seconds`` without numba compilation)."""
    out = {
        "task": task.name,
        "family": task.family,
        "origin": task.origin,
        "recipe": rec["recipe"],
        "seed": rec["seed"],
        "pmax": task.pmax if rec["pmax"] is None else rec["pmax"],
        "probability": rec["policy_probability"],
        "value": rec["estimated_probability"],
        **{
            k: rec[k]
            for k in (
                "value_error",
                "episodes",
                "steps",
                "seconds",
                "compile_seconds",
                "stop_reason",
                "success",
                "error",
                "lower_bound",
                "upper_bound",
                "p_min",
                "true_p_min",
                "n_star",
                "policy_choices",
                "floor_ratio",
            )
        },
    }
    floor = probability_floor(task)
    out.update(p_min_task=floor["task"], p_min_joint=floor["joint"])
    if out["seconds"] is None:  # failed: the cell's wall time
        out["seconds"] = rec.get("wall_seconds")
    if rec.get("missed_support") is not None:
        out["missed_support"] = rec["missed_support"]
    return out


# -- summaries ----------------------------------------------------------------------------
def summarise(runs: Sequence[dict]) -> dict:
    """Success rate, steps/seconds quantiles, value accuracy, worst ratio of some runs."""
    ok = [r for r in runs if r["error"] is None]

    def q(key: str, pct: float) -> float | None:
        vals = [r[key] for r in ok]
        return float(np.percentile(vals, pct)) if vals else None

    return {
        "runs": len(runs),
        "errors": len(runs) - len(ok),
        "success_rate": sum(r["success"] for r in runs) / len(runs) if runs else None,
        "steps_median": q("steps", 50),
        "steps_p90": q("steps", 90),
        "seconds_median": q("seconds", 50),
        "seconds_p90": q("seconds", 90),
        "value_within": (
            sum(r["value_error"] <= VALUE_TOLERANCE for r in ok) / len(ok) if ok else None
        ),
        "worst_ratio": min((r["probability"] / r["pmax"] for r in ok), default=None),
        # samples over the floor its certificate implies (n* times the policy's choices)
        "floor_median": _median([r.get("floor_ratio") for r in ok]),
    }


def _median(vals: Sequence[float | None]) -> float | None:
    have = [v for v in vals if v is not None]
    return float(np.median(have)) if have else None


def summary_tables(runs: Sequence[dict]) -> dict:
    """Per recipe: overall, per origin and per family summaries."""
    out: dict[str, dict] = {}
    for recipe in dict.fromkeys(r["recipe"] for r in runs):
        mine = [r for r in runs if r["recipe"] == recipe]
        out[recipe] = {
            "all": summarise(mine),
            "origin": {
                o: summarise([r for r in mine if r["origin"] == o])
                for o in dict.fromkeys(r["origin"] for r in mine)
            },
            "family": {
                f: summarise([r for r in mine if r["family"] == f])
                for f in dict.fromkeys(r["family"] for r in mine)
            },
        }
    return out


def _fmt(x: float | None, spec: str) -> str:
    return "-" if x is None else format(x, spec)


def print_table(recipe: str, table: dict, runs: Sequence[dict], max_failures: int = 40) -> None:
    """One table for a recipe, then its failing (task, seed) pairs."""
    head = (
        f"{'group':<28}{'runs':>6}{'success':>9}{'steps med':>12}{'p90':>12}"
        f"{'s med':>8}{'p90':>8}{'|U-p|<=.05':>11}{'worst p/Pmax':>13}{'errors':>7}"
        f"{'floor x':>9}"
    )
    print(
        f"\nrecipe {recipe} (success: p >= {SUCCESS_RATIO} Pmax; quantiles over runs without error)"
    )
    print(head)
    print("-" * len(head))
    groups = [("all", table["all"])]
    groups += [(f"origin {k}", v) for k, v in table["origin"].items()]
    groups += [(f"family {k}", v) for k, v in table["family"].items()]
    for name, s in groups:
        print(
            f"{name:<28}{s['runs']:>6}{_fmt(s['success_rate'], '.0%'):>9}"
            f"{_fmt(s['steps_median'], ',.0f'):>12}{_fmt(s['steps_p90'], ',.0f'):>12}"
            f"{_fmt(s['seconds_median'], '.2f'):>8}{_fmt(s['seconds_p90'], '.2f'):>8}"
            f"{_fmt(s['value_within'], '.0%'):>11}{_fmt(s['worst_ratio'], '.3f'):>13}"
            f"{s['errors']:>7}{_fmt(s.get('floor_median'), '.1f'):>9}"
        )
    failed: dict[str, list[dict]] = {}
    for r in runs:
        if r["recipe"] == recipe and not r["success"]:
            failed.setdefault(r["task"], []).append(r)
    if failed:
        print(
            f"failing: {sum(map(len, failed.values()))} runs on {len(failed)} tasks "
            "(task: seeds, p / Pmax or error)"
        )
        for name, rs in list(failed.items())[:max_failures]:
            seeds = ",".join(str(r["seed"]) for r in rs)
            what = "; ".join(
                r["error"][:60] if r["error"] else f"{r['probability']:.3f}/{r['pmax']:.3f}"
                for r in rs[:5]
            )
            print(f"  {name}: seeds {seeds}: {what}")
        if len(failed) > max_failures:
            print(f"  ... and {len(failed) - max_failures} more tasks")


def comparison(runs: Sequence[dict]) -> None:
    """One line per recipe: the numbers the issue compares recipes by."""
    print(
        f"\n{'recipe':<14}{'runs':>6}{'tasks':>7}{'success':>9}{'steps med':>12}"
        f"{'p90':>12}{'s med':>8}{'p90':>8}{'|U-p|<=.05':>11}"
    )
    for recipe in dict.fromkeys(r["recipe"] for r in runs):
        mine = [r for r in runs if r["recipe"] == recipe]
        s = summarise(mine)
        print(
            f"{recipe:<14}{s['runs']:>6}{len({r['task'] for r in mine}):>7}"
            f"{_fmt(s['success_rate'], '.1%'):>9}{_fmt(s['steps_median'], ',.0f'):>12}"
            f"{_fmt(s['steps_p90'], ',.0f'):>12}{_fmt(s['seconds_median'], '.2f'):>8}"
            f"{_fmt(s['seconds_p90'], '.2f'):>8}{_fmt(s['value_within'], '.0%'):>11}"
        )


def certificates(runs: Sequence[dict]) -> dict | None:
    """Soundness and tightness of the certificates the runs carry, per recipe: a
    violation is a lower bound above the policy's exact probability or an upper bound
    below Pmax; split by whether the assumption p_min held on the task's model (on its
    transitions and labels, and, where recorded, on its joint outcomes)."""
    mine = [r for r in runs if r.get("lower_bound") is not None and r["probability"] is not None]
    if not mine:
        return None
    out = {}
    groups = []
    for recipe in dict.fromkeys(r["recipe"] for r in mine):
        rs = [r for r in mine if r["recipe"] == recipe]
        groups += [
            (f"{recipe}: p_min holds", [r for r in rs if r["true_p_min"] >= r["p_min"]]),
            (f"{recipe}: p_min fails", [r for r in rs if r["true_p_min"] < r["p_min"]]),
        ]
        joint = [r for r in rs if r.get("p_min_joint") is not None]
        if joint:  # on outcomes (s', label): what a learner over joint outcomes assumes
            groups += [
                (f"{recipe}: joint >= p_min", [r for r in joint if r["p_min_joint"] >= r["p_min"]]),
                (f"{recipe}: joint < p_min", [r for r in joint if r["p_min_joint"] < r["p_min"]]),
            ]
    for name, group in groups:
        low = [r for r in group if r["lower_bound"] > r["probability"] + 1e-9]
        up = [r for r in group if r["upper_bound"] < r["pmax"] - 1e-9]
        ratios = [r["lower_bound"] / r["probability"] for r in group if r["probability"] > 0]
        out[name] = {
            "runs": len(group),
            "lower_violations": len(low),
            "upper_violations": len(up),
            "median_lower_over_p": float(np.median(ratios)) if ratios else None,
            "share_lower_ge_095p": (
                sum(x >= 0.95 for x in ratios) / len(ratios) if ratios else None
            ),
            "median_gap": float(np.median([r["upper_bound"] - r["lower_bound"] for r in group]))
            if group
            else None,
            "share_gap_le_001": (
                sum(r["upper_bound"] - r["lower_bound"] <= 0.01 + 1e-12 for r in group) / len(group)
                if group
                else None
            ),
        }
    trap = [r for r in mine if r.get("missed_support")]
    print(
        f"\nknown choices whose samples missed a true successor: in {len(trap)} of "
        f"{len(mine)} runs ({sum(r['missed_support'] for r in trap)} choices); of those "
        f"runs {sum(not r['success'] for r in trap)} failed"
    )
    print(f"\ncertificates (delta {mine[0].get('delta', 0.05)}, p_min {mine[0]['p_min']}):")
    print(
        f"{'':<32}{'runs':>6}{'LB > p':>8}{'UB < Pmax':>10}{'med LB/p':>10}"
        f"{'LB>=.95p':>10}{'med gap':>9}{'gap<=.01':>9}"
    )
    for name, c in out.items():
        print(
            f"{name:<32}{c['runs']:>6}{c['lower_violations']:>8}{c['upper_violations']:>10}"
            f"{_fmt(c['median_lower_over_p'], '.3f'):>10}"
            f"{_fmt(c['share_lower_ge_095p'], '.0%'):>10}{_fmt(c['median_gap'], '.3f'):>9}"
            f"{_fmt(c['share_gap_le_001'], '.0%'):>9}"
        )
    return out


def report(paths: Sequence[str]) -> int:
    """Print the tables of saved result files (runs of the same recipe merged)."""
    import json

    runs: list[dict] = []
    for path in paths:
        runs += json.loads(Path(path).read_text())["runs"]
    tables = summary_tables(runs)
    for recipe, table in tables.items():
        print_table(recipe, table, runs, max_failures=10)
    comparison(runs)
    certificates(runs)
    return 0


def _task_info(t: Task) -> dict:
    return {
        "name": t.name,
        "family": t.family,
        "origin": t.origin,
        "task": t.task,
        "pmax": t.pmax,
        "states": t.model.num_states,
        "product_states": t.product_states,
        "tau": t.model.horizon,
        "p_min": probability_floor(t),
    }


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    return x if isinstance(x, str | int | float | bool | type(None)) else repr(x)


def select(
    tasks: list[Task],
    families: Sequence[str] | None,
    origins: Sequence[str] | None,
    limit: int | None,
) -> list[Task]:
    """Filter by family and origin; ``limit``: that many tasks spread evenly over the rest."""
    if families:
        tasks = [t for t in tasks if t.family in families]
    if origins:
        tasks = [t for t in tasks if t.origin in origins]
    if limit is not None and 0 < limit < len(tasks):
        tasks = [tasks[i * len(tasks) // limit] for i in range(limit)]
    return tasks


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--recipes",
        default="bounded,model-based",
        help="comma-separated recipe names (default: the default learner and the former one)",
    )
    ap.add_argument("--seeds", type=int, default=5, help="learning seeds 0..N-1 (default 5)")
    ap.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    ap.add_argument(
        "--ray",
        metavar="ADDRESS",
        default=None,
        help="run the cells as Ray tasks ('auto', an address, or 'local')",
    )
    ap.add_argument(
        "--sweep-dir",
        metavar="DIR",
        default=None,
        help="the sweep's folder: one record per run, so a rerun skips the runs "
        "done (default: OUT without .json, plus .sweep)",
    )
    ap.add_argument(
        "--force", action="store_true", help="reuse --sweep-dir although it holds another selection"
    )
    ap.add_argument("--retry-failed", action="store_true", help="rerun failed runs")
    ap.add_argument(
        "--limit", type=int, default=None, help="only N tasks, spread evenly over the selected ones"
    )
    ap.add_argument(
        "--family",
        nargs="+",
        action="extend",
        default=None,
        help=f"only these families ({', '.join(FAMILIES)}, bundled, mungojerrie; "
        f"stress: {', '.join(STRESS_FAMILIES)})",
    )
    ap.add_argument(
        "--origin",
        nargs="+",
        action="extend",
        default=None,
        choices=ORIGINS,
        help="only these origins (stress only when named)",
    )
    ap.add_argument("--suite-seed", type=int, default=0, help="seed of the generator")
    ap.add_argument("--list", action="store_true", help="print the tasks and exit")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "suite.json"))
    ap.add_argument(
        "--max-seconds",
        type=float,
        default=None,
        help="wall-time cap per run (stopped between chunks; default none)",
    )
    ap.add_argument(
        "--skip-done",
        metavar="JSON",
        nargs="+",
        default=None,
        help="skip the (task, recipe, seed) runs already in these result files",
    )
    ap.add_argument(
        "--report",
        nargs="+",
        metavar="JSON",
        help="print the tables of saved results (merged) and exit",
    )
    args = ap.parse_args(argv)
    if args.report:
        return report(args.report)
    recipes = [r.strip() for r in args.recipes.split(",") if r.strip()]
    for r in recipes:
        try:
            recipe_settings(r)
        except KeyError:
            raise SystemExit(f"no recipe {r!r}") from None

    known = {*FAMILIES, "bundled", "mungojerrie", *STRESS_FAMILIES}
    if args.family and not set(args.family) <= known:
        raise SystemExit(
            f"unknown family {sorted(set(args.family) - known)} (have: {', '.join(sorted(known))})"
        )

    stress = sorted(set(args.family or ()) & set(STRESS_FAMILIES))
    if args.origin and "stress" in args.origin and not stress:
        stress = list(STRESS_FAMILIES)
    t0 = time.perf_counter()
    try:
        if (
            stress
            and set(args.origin or ["stress"]) == {"stress"}
            and set(args.family or stress) <= set(STRESS_FAMILIES)
        ):
            all_tasks = stress_tasks(args.suite_seed, families=stress)  # nothing else asked for
        else:
            all_tasks = generate(args.suite_seed, stress=stress)
    except KeyboardInterrupt:
        print("\ninterrupted while generating the suite")
        return 130
    gen_seconds = time.perf_counter() - t0
    tasks = select(all_tasks, args.family, args.origin, args.limit)
    counts = {o: sum(t.origin == o for t in all_tasks) for o in ORIGINS}
    print(
        f"generated {len(all_tasks)} tasks (seed {args.suite_seed}) in {gen_seconds:.1f} s: "
        + ", ".join(f"{o} {n}" for o, n in counts.items())
        + f"; {sum(t.pmax < 1 - 1e-9 for t in all_tasks)} with Pmax < 1; "
        f"selected {len(tasks)}" + ("" if stress else " (stress tasks: opt-in, --origin stress)")
    )
    if args.list:
        print(
            f"{'name':<34}{'family':<15}{'origin':<12}{'states':>7}{'product':>9}"
            f"{'tau':>5}{'Pmax':>8}{'p_min':>9}{'task':>9}{'joint':>9}  task"
        )
        for t in tasks:
            floor = probability_floor(t)
            print(
                f"{t.name:<34}{t.family:<15}{t.origin:<12}{t.model.num_states:>7}"
                f"{t.product_states:>9}{t.model.horizon:>5}{t.pmax:>8.4f}"
                f"{floor['model']:>9.4f}{floor['task']:>9.4f}{floor['joint']:>9.5f}"
                f"  {t.task[:60]}"
            )
        return 0

    runs: list[dict] = []
    doc: dict[str, Any] = {
        "benchmark": "suite",
        "command": sys.argv if argv is None else ["suite.py", *argv],
        "suite_seed": args.suite_seed,
        "seeds": args.seeds,
        "recipes": {r: _jsonable(recipe_settings(r)) for r in recipes},
        "success": f"p >= {SUCCESS_RATIO} * pmax - 1e-9",
        "generation_seconds": gen_seconds,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "tasks": [_task_info(t) for t in tasks],
        "complete": False,
    }
    index = {t.name: i for i, t in enumerate(tasks)}
    skip: set[tuple[str, str, int]] = set()
    for path in args.skip_done or ():
        import json

        skip |= {
            (r["task"], r["recipe"], r["seed"]) for r in json.loads(Path(path).read_text())["runs"]
        }
    todo = [
        c
        for c in cells(tasks, recipes, args.seeds, args.max_seconds)
        if (c.model, c.recipe, c.seed) not in skip
    ]
    by_name = {t.name: t for t in tasks}
    last_write = [0.0]

    def write(force: bool = False) -> None:
        if force or time.perf_counter() - last_write[0] > 10.0:
            order = sorted(
                runs, key=lambda r: (recipes.index(r["recipe"]), index[r["task"]], r["seed"])
            )
            atomic.write_json(args.out, {**doc, "summary": summary_tables(order), "runs": order})
            last_write[0] = time.perf_counter()

    def done(rec: dict, finished: int, total: int) -> None:
        runs.append(run_record(rec, by_name[rec["model"]]))
        if finished % max(1, total // 20) == 0 or finished == total:
            ok = sum(r["success"] for r in runs)
            print(
                f"  [{time.perf_counter() - t0:7.1f} s] {finished}/{total} runs, {ok} successes",
                flush=True,
            )
        write()

    sweep_dir = (
        Path(args.sweep_dir)
        if args.sweep_dir
        else Path(args.out).with_suffix("").with_name(Path(args.out).stem + ".sweep")
    )
    spec = {k: doc[k] for k in ("benchmark", "suite_seed", "seeds", "recipes")}
    interrupted = False
    try:
        summary = run_sweep(
            todo,
            sweep_dir,
            jobs=args.jobs,
            ray=args.ray,
            models={t.name: t.model for t in tasks},
            spec=spec,
            force=args.force,
            retry_failed=args.retry_failed,
            progress=done,
        )
        if summary["records"]:
            summary_figure(summary["records"], sweep_dir / "summary.png")
        fresh = {(r["task"], r["recipe"], r["seed"]) for r in runs}
        runs += [
            run_record(r, by_name[r["model"]])
            for r in summary["records"]
            if (r["model"], r["recipe"], r["seed"]) not in fresh
        ]  # kept from before
        print(
            f"  {summary['ran']} runs now, {summary['skipped']} kept from {sweep_dir}", flush=True
        )
    except KeyboardInterrupt:
        interrupted = True
        print("\ninterrupted: keeping the finished runs", flush=True)
    except LtlrlError as exc:
        raise SystemExit(f"suite.py: {exc}") from None

    doc["complete"] = not interrupted
    doc["seconds"] = time.perf_counter() - t0
    write(force=True)
    order = sorted(runs, key=lambda r: (recipes.index(r["recipe"]), index[r["task"]], r["seed"]))
    tables = summary_tables(order)
    for recipe, table in tables.items():
        print_table(recipe, table, order)
    certificates(order)
    print(f"\ntotal {time.perf_counter() - t0:.1f} s; wrote {args.out}")
    return 130 if interrupted else 0


if __name__ == "__main__":
    raise SystemExit(main())
