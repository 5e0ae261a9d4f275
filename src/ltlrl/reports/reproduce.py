"""``ltlrl reproduce``: the paper's results, beside the published values, with figures.

Cases: ``example1`` (why the frontier is needed), ``case1`` (maximum satisfaction
probability per start cell), ``case2`` and ``case3`` (label uncertainty), ``office``
(corridor S6 avoided), ``reward-density`` (E-LDGBA against LDBA) and ``scalability``
(refined maps); :func:`reproduce` adds a page of every case's learning curve. Each writes
figures (PNG and SVG) and a section of ``report.md`` with every table: the published
value beside ours, and the exact value beside the learned one.
"""

from __future__ import annotations

import dataclasses
import itertools
import time
from pathlib import Path
from typing import Any

import numpy as np

from ltlrl.atomic import write_text
from ltlrl.reports import plots

CASE1_PUBLISHED = [[1, 1, 0, 1], [1, 1, 0.9, 1], [1, 1, 0, 1], [1, 1, 1, 1], [1, 0, 0.9, 0]]
CASES = ("example1", "case1", "case2", "case3", "office", "reward-density", "scalability")


def _example(name: str) -> Path:
    """A bundled example's file (shipped in the package: works outside a checkout)."""
    from ltlrl.models import bundled

    return bundled.path(name)


def _best_memoryless(product) -> float:
    """Exact best probability over every memoryless deterministic policy (small products)."""
    from ltlrl.analysis import policy_probability_product

    ranges = [
        range(int(product.choice_ptr[x]), int(product.choice_ptr[x + 1]))
        for x in range(product.num_states)
    ]
    total = int(np.prod([len(r) for r in ranges], dtype=np.float64))
    if total > 1 << 16:
        raise ValueError(f"{total} policies: too many to enumerate")
    best = 0.0
    for combo in itertools.product(*ranges):
        best = max(best, policy_probability_product(product, np.array(combo)))
    return best


def reproduce_example1(out: Path, seed: int = 0, episodes: int = 500) -> dict:
    from ltlrl import learn
    from ltlrl.analysis import max_probability
    from ltlrl.automata import translate
    from ltlrl.models import load_model
    from ltlrl.product import build_product

    model = load_model(_example("example1.json"))
    assert model.task is not None  # every bundled example records its task
    aut = translate(model.task)
    pmax = max_probability(model, aut, frontier=False, strategy=False).pmax
    plain = _best_memoryless(build_product(model, aut, frontier=False))
    ep = _best_memoryless(build_product(model, aut, frontier=True))
    res = learn(model, aut, "paper", seed=seed, episodes=episodes, check_every=10)
    fig = plots.learning_curve_figure(
        res.check_episode,
        res.check_probability,
        pmax,
        values=res.curve_value,
        title=f"example 1: {model.task}",
    )
    plots.save(fig, out / "example1_learning_curve")
    rows = [
        ("Pmax (with memory)", "1", f"{pmax:.6g}"),
        ("best memoryless policy, plain product (no frontier)", "0", f"{plain:.6g}"),
        ("best memoryless policy, EP-MDP (frontier)", "1", f"{ep:.6g}"),
        (
            f"learned policy, exact probability ({res.episodes} episodes, seed {seed})",
            "1",
            f"{res.policy_probability:.6g}",
        ),
    ]
    md = [
        "## Example 1 (Fig. 1): why the frontier is needed",
        "",
        f"Task `{model.task}` on the 3-state MDP of Fig. 1.",
        "",
        "| quantity | paper | ltlrl |",
        "|---|---:|---:|",
    ]
    md += [f"| {a} | {b} | {c} |" for a, b, c in rows]
    md += ["", "![learning curve](example1_learning_curve.png)", ""]
    return {
        "markdown": "\n".join(md),
        "pmax": pmax,
        "plain_memoryless": plain,
        "ep_memoryless": ep,
        "learned": res.policy_probability,
        "curves": [("example 1", res.check_episode, res.check_probability, pmax, res.curve_value)],
    }


def reproduce_case1(out: Path, seed: int = 0, episodes: int = 20000) -> dict:
    from ltlrl import learn
    from ltlrl.analysis import max_probability_each_state
    from ltlrl.automata import translate
    from ltlrl.models import load_model

    model = load_model(_example("case1.toml"))
    assert model.task is not None and model.grid is not None
    aut = translate(model.task)
    exact = max_probability_each_state(model, aut)
    options: dict[str, Any] = {"episodes": episodes, "check_every": 10}
    learned_u = np.zeros(model.num_states)
    learned_p = np.zeros(model.num_states)
    actions = []
    first = None
    for s in range(model.num_states):
        start = dataclasses.replace(model, initial=s)
        res = learn(start, aut, "robust", seed=seed, **options)
        learned_u[s] = res.value
        learned_p[s] = res.policy_probability
        sets, probs = model.labels(s)
        actions.append(res.action(s, int(sets[np.argmax(probs)]), aut.initial))
        if s == model.initial:
            first = res
    assert first is not None  # the initial state is one of the start states
    import matplotlib.pyplot as plt

    g = model.grid
    fig, axes = plt.subplots(1, 3, figsize=(3.3 * g.cols + 4, 1.1 * g.rows + 1))
    plots.grid_figure(model, exact, title="case 1: exact Pmax per start cell", ax=axes[0])
    plots.grid_figure(
        model,
        learned_u,
        actions,
        ax=axes[1],
        vmax=max(1e-9, learned_u.max()),
        title="learned U per start cell (estimate), greedy policy",
    )
    plots.grid_figure(
        model, learned_p, ax=axes[2], title="exact P of the policy learned from each cell"
    )
    plots.save(fig, out / "case1_values")
    fig = plots.learning_curve_figure(
        first.check_episode,
        first.check_probability,
        float(exact[model.initial]),
        values=first.curve_value,
        title="case 1 from (0,0)",
    )
    plots.save(fig, out / "case1_learning_curve")
    published = np.array(CASE1_PUBLISHED, dtype=float)
    grid_exact = plots.cell_grid(model, exact)
    grid_learned = plots.cell_grid(model, learned_p)
    md = [
        "## Case 1 (Fig. 2): maximum satisfaction probability per start cell",
        "",
        f"Task `{model.task}`; cells (row, col), row 0 at the top. Each cell: published "
        "/ exact (ltlrl) / exact probability of the policy learned from that cell "
        f"(robust recipe, ≤ {episodes} episodes, seed {seed}).",
        "",
        "| row | " + " | ".join(f"col {c}" for c in range(g.cols)) + " |",
        "|---|" + "---|" * g.cols,
    ]
    for r in range(g.rows):
        cells = [
            f"{published[r, c]:g} / {grid_exact[r, c]:.4g} / {grid_learned[r, c]:.4g}"
            for c in range(g.cols)
        ]
        md.append(f"| {r} | " + " | ".join(cells) + " |")
    agree = bool(np.allclose(grid_exact, published, atol=1e-9))
    md += [
        "",
        f"Exact values equal the published table: **{'yes' if agree else 'NO'}**.",
        "",
        "![values](case1_values.png)",
        "",
        "![learning curve](case1_learning_curve.png)",
        "",
    ]
    return {
        "markdown": "\n".join(md),
        "exact": grid_exact.tolist(),
        "learned": grid_learned.tolist(),
        "agrees_with_published": agree,
        "curves": [
            (
                "case 1 from (0,0)",
                first.check_episode,
                first.check_probability,
                float(exact[model.initial]),
                first.curve_value,
            )
        ],
    }


def reproduce_label_case(name: str, out: Path, seed: int = 0, episodes: int = 50_000) -> dict:
    """Cases 2 and 3 (Fig. 3): the map with bases, obstacle and supply probabilities, a
    25-step trajectory of the learned policy, and its exact probability beside Pmax."""
    from ltlrl import learn
    from ltlrl.automata import translate
    from ltlrl.models import load_model
    from ltlrl.reports.run_figures import greedy_trajectory

    model = load_model(_example(f"{name}.toml"))
    assert model.task is not None and model.horizon is not None and model.grid is not None
    aut = translate(model.task)
    res = learn(model, aut, "robust", seed=seed, episodes=episodes, check_every=10)
    policy = res.best_product_policy if res.best_product_policy is not None else res.product_policy
    assert res.product is not None and policy is not None  # verified: scored on the product
    best = res.best_probability if res.best_probability is not None else res.policy_probability
    import matplotlib.pyplot as plt

    from ltlrl.analysis import max_probability_lifted, policy_flow

    exact = max_probability_lifted(res.product)
    assert exact.strategy is not None  # asked for by default
    path = greedy_trajectory(res.product, policy, 25, seed)
    long_path = greedy_trajectory(res.product, policy, model.horizon, seed)
    opt_path = greedy_trajectory(exact.product, exact.strategy, model.horizon, seed)
    arrivals = _base_arrivals(model, policy_flow(res.product, policy, model.horizon))
    opt_arrivals = _base_arrivals(model, policy_flow(exact.product, exact.strategy, model.horizon))
    runs = 200
    all_bases = _all_bases_within(model, res.product, policy, model.horizon, runs, seed)
    opt_all_bases = _all_bases_within(
        model, exact.product, exact.strategy, model.horizon, runs, seed
    )
    g = model.grid
    fig, axes = plt.subplots(1, 3, figsize=(3.3 * g.cols + 3, 1.1 * g.rows + 1.4))
    plots.trajectory_figure(
        model,
        path,
        title=f"{name}: 25 steps of the learned policy",
        ax=axes[0],
        task=model.task,
        legend=False,
    )
    plots.trajectory_figure(
        model,
        long_path,
        ax=axes[1],
        title=f"learned policy, {model.horizon} steps (P = {best:.3g})",
        task=model.task,
        legend=False,
    )
    plots.trajectory_figure(  # one legend, right of the last panel
        model,
        opt_path,
        ax=axes[2],
        title=f"exact optimal strategy, {model.horizon} steps (P = {exact.pmax:.3g})",
        task=model.task,
    )
    fig.tight_layout()
    plots.save(fig, out / f"{name}_trajectory")
    fig = plots.learning_curve_figure(
        res.check_episode,
        res.check_probability,
        res.pmax,
        values=res.curve_value,
        title=f"{name}: {model.task}",
    )
    plots.save(fig, out / f"{name}_learning_curve")
    md = [
        f"## {name.capitalize()[:-1]} {name[-1]} (Fig. 3): label uncertainty",
        "",
        f"Task `{model.task}`, τ = {model.horizon}; learned with the robust recipe "
        f"(seed {seed}), stopped: {res.stop_reason} after {res.episodes} episodes, "
        f"{res.steps:,} steps, {res.seconds:.2f} s.",
        "",
        "| quantity | paper | ltlrl |",
        "|---|---:|---:|",
        f"| exact Pmax from the start | 1 | {res.pmax:.6g} |",
        f"| exact probability of the learned policy | – | {best:.6g} |",
        "",
        f"Expected arrivals at each base in τ = {model.horizon} steps (exact, from the "
        "policy's chain): learned policy "
        + ", ".join(f"{b} {n:.2f}" for b, n in arrivals.items())
        + "; the exact optimal strategy of `ltlrl check` "
        + ", ".join(f"{b} {n:.2f}" for b, n in opt_arrivals.items())
        + f". Runs (of {runs} simulated) that visit every base within τ steps: learned "
        f"{all_bases:.0%}, exact optimal {opt_all_bases:.0%}. Probability is all the "
        "objective rewards once γ_F → 1, not speed, so a learned policy may be as safe as "
        "the optimum and much slower; and where every direct move risks a cell that may "
        "carry Obs, a maximum-probability policy pushes against a wall and waits for a "
        "slip"
        + (
            ": case 2 leaves Base1 at (4,4) that way, since moving W enters (4,3) "
            "(Obs 0.1) and moving N may slip there."
            if name == "case2"
            else "."
        ),
        "",
        f"![trajectory]({name}_trajectory.png)",
        "",
        f"![learning curve]({name}_learning_curve.png)",
        "",
    ]
    return {
        "markdown": "\n".join(md),
        "pmax": res.pmax,
        "learned": best,
        "path": path,
        "arrivals": arrivals,
        "optimal_arrivals": opt_arrivals,
        "all_bases_within_tau": all_bases,
        "optimal_all_bases_within_tau": opt_all_bases,
        "curves": [
            (
                name.replace("case", "case "),
                res.check_episode,
                res.check_probability,
                res.pmax,
                res.curve_value,
            )
        ],
    }


#: Fig. 5's floor plan, roughly: S1 along the top, S8 along the bottom, S6 on the right
#: beside Obs, S0 on the left.
OFFICE_LAYOUT = {
    "S0": (0.0, 0.0),
    "S1": (1.5, 1.2),
    "S3": (0.9, 2.4),
    "S2": (2.1, 2.4),
    "S5": (3.3, 2.4),
    "S6": (4.0, 0.0),
    "Obs": (5.3, 0.0),
    "S8": (1.5, -1.2),
    "S7": (0.9, -2.4),
    "S9": (2.1, -2.4),
}


def reproduce_office(out: Path, seed: int = 0, episodes: int = 50_000) -> dict:
    """Fig. 5: the office room graph with the learned policy's moves; the policy never
    enters corridor S6, and neither can any policy that satisfies the task with P > 0
    while using S6 forever."""
    from ltlrl import learn
    from ltlrl.analysis import max_probability, policy_flow, policy_visit_probability
    from ltlrl.automata import translate
    from ltlrl.logic import parse
    from ltlrl.models import load_model

    model = load_model(_example("office.json"))
    assert model.task is not None and model.horizon is not None
    aut = translate(model.task)
    res = learn(model, aut, "robust", seed=seed, episodes=episodes, check_every=10)
    policy = res.best_product_policy if res.best_product_policy is not None else res.product_policy
    assert res.product is not None and policy is not None  # verified: scored on the product
    s6 = model.state_names.index("S6")
    p_s6 = policy_visit_probability(res.product, policy, [s6])
    flow = policy_flow(res.product, policy, model.horizon)
    visits = flow.sum(axis=0)
    visits[model.initial] += 1.0
    task = parse(model.task)
    via_s6 = max_probability(
        model, parse(f"({task}) & G F S6"), frontier=False, strategy=False
    ).pmax
    without_s6 = max_probability(
        model, parse(f"({task}) & G !S6"), frontier=False, strategy=False
    ).pmax
    best = res.best_probability if res.best_probability is not None else res.policy_probability
    positions = OFFICE_LAYOUT if set(OFFICE_LAYOUT) == set(model.state_names) else None
    fig = plots.graph_figure(
        model,
        flow,
        positions=positions,
        highlight=("S6", "Obs"),
        node_values=np.minimum(visits / max(visits.max(), 1e-12), 1.0),
        value_label="expected visits (relative to the most visited)",
        title=f"office: the learned policy's moves in τ = {model.horizon} steps\n"
        f"(arrow width ∝ expected count); P(ever enters S6) = {p_s6:.3g}, "
        f"P(task) = {best:.3g}",
    )
    plots.save(fig, out / "office_policy")
    fig = plots.learning_curve_figure(
        res.check_episode,
        res.check_probability,
        res.pmax,
        values=res.curve_value,
        title=f"office: {model.task}",
    )
    plots.save(fig, out / "office_learning_curve")
    names = model.state_names
    top = sorted(
        ((flow[a, b], names[a], names[b]) for a, b in zip(*np.nonzero(flow > 1e-9))), reverse=True
    )[:8]
    md = [
        "## Office (Fig. 5): the policy avoids corridor S6",
        "",
        f"Task `{model.task}`, τ = {model.horizon}, on the abstract PL-MDP of "
        "`examples/office.json` (its `assumptions` field lists every reading of Fig. 5). "
        f"Learned with the robust recipe (seed {seed}), stopped: {res.stop_reason} after "
        f"{res.episodes} episodes.",
        "",
        "| quantity | paper | ltlrl |",
        "|---|---:|---:|",
        f"| exact Pmax from S0 | – | {res.pmax:.6g} |",
        f"| exact probability of the learned policy | – | {best:.6g} |",
        f"| probability that the learned policy ever enters S6 | 0 (avoids S6) | {p_s6:.6g} |",
        f"| Pmax of the task ∧ G F S6 (use S6 forever) | 0 | {via_s6:.6g} |",
        f"| Pmax of the task ∧ G ¬S6 (never S6) | – | {without_s6:.6g} |",
        "",
        f"Most frequent moves of the learned policy in its first {model.horizon} steps "
        "(expected count): " + ", ".join(f"{a}→{b} {w:.1f}" for w, a, b in top) + ".",
        "",
        "![office policy](office_policy.png)",
        "",
        "![learning curve](office_learning_curve.png)",
        "",
    ]
    return {
        "markdown": "\n".join(md),
        "pmax": res.pmax,
        "learned": best,
        "p_enter_s6": p_s6,
        "pmax_via_s6": via_s6,
        "pmax_without_s6": without_s6,
        "curves": [("office", res.check_episode, res.check_probability, res.pmax, res.curve_value)],
    }


def _bases(model) -> dict[str, np.ndarray]:
    """BaseN -> mask of the MDP states that surely carry it."""
    return {
        prop: np.array(
            [all(m >> i & 1 for m in model.labels(s)[0].tolist()) for s in range(model.num_states)]
        )
        for i, prop in enumerate(model.props)
        if prop.startswith("Base")
    }


def _base_arrivals(model, flow) -> dict[str, float]:
    """Expected arrivals at the cells that surely carry each BaseN, from a flow matrix
    (:func:`ltlrl.analysis.policy_flow`): moves into such a cell from another cell."""
    out = {}
    for prop, sure in _bases(model).items():
        into = flow[:, sure].copy()
        into[sure] = 0.0  # moves inside the base are not arrivals
        out[prop] = float(into.sum())
    return dict(sorted(out.items()))


def _all_bases_within(model, product, policy, steps: int, runs: int, seed: int) -> float:
    """Fraction of ``runs`` simulated runs of ``policy`` that visit a cell surely carrying
    each BaseN within ``steps`` moves (Monte Carlo; seeds seed..seed+runs-1)."""
    from ltlrl.reports.run_figures import greedy_trajectory

    bases = list(_bases(model).values())
    hits = 0
    for k in range(runs):
        seen = np.zeros(model.num_states, dtype=bool)
        seen[greedy_trajectory(product, policy, steps, seed + k)] = True
        hits += all((seen & b).any() for b in bases)
    return hits / runs


#: The reward-density runs' settings beside the paper recipe's: the full episode budget,
#: no checkpoints, no convergence stop (the curve of every episode is the result).
DENSITY_SETTINGS = {"check_every": None, "tolerance": 0.0}
DENSITY_AUTOMATA = {"E-LDGBA": "e-ldgba", "LDBA": "ldba"}


def density_cells(seed: int = 0, episodes: int = 1000, runs: int = 100) -> list:
    """The reward-density study as sweep cells (:mod:`ltlrl.sweep`): case 2 with the
    paper recipe, seeds ``seed .. seed + runs - 1``, once with the E-LDGBA and once with
    the LDBA, each keeping its reward-per-episode curve."""
    from ltlrl.sweep import Cell

    return [
        Cell.make(
            "case2",
            None,
            "paper",
            seed + i,
            {**DENSITY_SETTINGS, "episodes": episodes},
            automaton=aut,
            curves=("curve_reward",),
        )
        for aut in DENSITY_AUTOMATA.values()
        for i in range(runs)
    ]


def reproduce_reward_density(
    out: Path,
    seed: int = 0,
    episodes: int = 1000,
    runs: int = 100,
    jobs: int = 1,
    ray: str | None = None,
) -> dict:
    """Fig. 4: reward per episode on case 2, E-LDGBA (3 sets) against the LDBA (1 set,
    round counter), mean ± std over ``runs`` runs with the paper's defaults.

    The runs are a sweep (:func:`density_cells`) in ``out/sweeps/reward-density``: on
    ``jobs`` processes or on Ray (``ray``: an address, "auto" or "local"); an interrupted
    study continues where it stopped, and a rerun with other numbers starts afresh."""
    import matplotlib.pyplot as plt

    from ltlrl.automata import translate
    from ltlrl.automata.degeneralize import degeneralize
    from ltlrl.models import load_model
    from ltlrl.sweep import run_sweep

    model = load_model(_example("case2.toml"))
    assert model.task is not None
    eldgba = translate(model.task)
    ldba = degeneralize(eldgba)
    cells = density_cells(seed, episodes, runs)
    swept = run_sweep(
        cells,
        out / "sweeps" / "reward-density",
        jobs=jobs,
        ray=ray,
        models={"case2": model},
        force=True,
        spec={"study": "reward-density", "seed": seed, "episodes": episodes, "runs": runs},
    )
    from ltlrl.reports.sweep_figure import summary_figure

    summary_figure(swept["records"], out / "sweeps" / "reward-density" / "summary.png")
    failed = [r for r in swept["records"] if r["status"] != "ok"]
    if failed:
        from ltlrl.errors import ReportError

        raise ReportError(f"{len(failed)} reward-density runs failed: {failed[0]['error']}")
    curves = {
        name: np.array(
            [r["curves"]["curve_reward"] for r in swept["records"] if r["automaton"] == aut]
        )
        for name, aut in DENSITY_AUTOMATA.items()
    }
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    x = np.arange(1, episodes + 1)
    sets = {"E-LDGBA": eldgba.acceptance_sets, "LDBA": ldba.acceptance_sets}
    for name, color in (("E-LDGBA", "tab:blue"), ("LDBA", "tab:orange")):
        mean, std = curves[name].mean(axis=0), curves[name].std(axis=0)
        n = sets[name]
        ax.plot(x, mean, color=color, label=f"{name} ({n} accepting set{'' if n == 1 else 's'})")
        ax.fill_between(x, mean - std, mean + std, color=color, alpha=0.2)
    ax.set_xlabel("episode")
    ax.set_ylabel("reward collected per episode")
    ax.set_title(f"case 2, {runs} runs, mean ± std")
    ax.legend()
    fig.tight_layout()
    plots.save(fig, out / "reward_density")
    marks = [e for e in (100, 400, 500, 1000) if e <= episodes]
    md = [
        "## Reward density (Fig. 4): E-LDGBA against LDBA",
        "",
        f"Case 2, {runs} runs × {episodes} episodes (τ = {model.horizon}), paper's "
        "defaults; mean reward per episode (± std) at selected episodes. Published shape: "
        "E-LDGBA about 0.10 by episode 500; LDBA near 0 until about episode 400 and about "
        "0.01 by episode 1000.",
        "",
        "| episode | " + " | ".join(curves) + " |",
        "|---:|" + "---:|" * len(curves),
    ]
    for e in marks:
        md.append(
            f"| {e} | "
            + " | ".join(
                f"{curves[n][:, e - 1].mean():.4f} ± {curves[n][:, e - 1].std():.4f}"
                for n in curves
            )
            + " |"
        )
    md += ["", "![reward density](reward_density.png)", ""]
    return {"markdown": "\n".join(md), "mean": {n: curves[n].mean(axis=0).tolist() for n in curves}}


PAPER_SCALABILITY = {15: (225, 800), 25: (625, 2000), 40: (1600, 5000)}


SCALABILITY_SIDES = (15, 25, 40, 100)


def scalability_side(side: int, seed: int = 0, episodes: int = 20_000) -> dict:
    """One row of Table I (the map refined to ``side`` × ``side``): independent of the
    other rows, so ``reproduce --jobs`` runs the rows side by side."""
    from ltlrl import learn
    from ltlrl.analysis import policy_reach_probability, policy_visit_probability, reward_optimal
    from ltlrl.automata import translate
    from ltlrl.learning.settings import QLearning
    from ltlrl.models import load_grid_toml

    model = load_grid_toml(_example("case2.toml"), refine=side // 5)
    assert model.task is not None and model.horizon is not None and model.grid is not None
    aut = translate(model.task)
    tau = model.horizon * (side // 5)  # episodes long enough to cross the refined map
    res = learn(model, aut, "robust", seed=seed, episodes=episodes, check_every=100, steps=tau)
    assert res.product is not None and res.product_policy is not None  # verified
    assert res.policy_probability is not None and isinstance(res.settings, QLearning)
    optimum = reward_optimal(res.product, res.settings.r_f, res.settings.gamma_f).probability
    obs = model.props.index("Obs")
    risky = [
        s for s in range(model.num_states) if any(m >> obs & 1 for m in model.labels(s)[0].tolist())
    ]
    p_obs = policy_visit_probability(res.product, res.product_policy, risky)
    p_sink = policy_reach_probability(res.product, res.product_policy, [res.product.sink])
    p_loop = max(0.0, 1.0 - p_sink - res.policy_probability)
    curve = (
        f"case 2 on {side} × {side}",
        res.check_episode,
        res.check_probability,
        res.pmax,
        res.curve_value,
    )
    paper = PAPER_SCALABILITY.get(side)
    best = res.best_probability or 0.0
    row: dict[str, Any] = {
        "side": side,
        "tau": tau,
        "mdp_states": model.num_states,
        "product_states": res.product.num_states,
        "pmax": res.pmax,
        "episodes": res.episodes,
        "steps": res.steps,
        "seconds": res.seconds,
        "best_probability": best,
        "stop_reason": res.stop_reason,
        "discounted_optimum_probability": optimum,
        "p_obs_cell": p_obs,
        "p_violated": p_sink,
        "p_loop": p_loop,
    }
    # The model-based learner beside it (the quicker of ltlrl's two model-learning
    # recipes on these maps): online from the start state, the model a simulator
    # only; its policy scored exactly afterwards, its certificate from its own samples.
    from ltlrl.verify import policy_probability_of_rows

    mb = learn(model, aut, "model-based", seed=seed, verify=False, steps=tau)
    cert = mb.certificate or {}
    row["model_based"] = {
        "steps": mb.steps,
        "seconds": mb.seconds,
        "stop_reason": mb.stop_reason,
        "probability": policy_probability_of_rows(mb.spec, res.product, mb.policy),
        "lower_bound": cert.get("lower_bound"),
        "upper_bound": cert.get("upper_bound"),
        "certificate_seconds": cert.get("seconds"),
    }
    line = (
        f"| {side} × {side} | {model.num_states} ({paper[0] if paper else '–'}) | "
        f"{res.product.num_states} | {res.pmax:.4g} | {paper[1] if paper else '–'} | "
        f"{tau} | {res.episodes} | {res.steps:,} | {res.seconds:.2f} | {best:.4g} | "
        f"{res.stop_reason} | {optimum:.4g} | {p_obs:.4g} | {p_sink:.4g} | "
        f"{p_loop:.4g} |"
    )
    return {"row": row, "line": line, "curve": curve}


def reproduce_scalability(
    out: Path, seed: int = 0, episodes: int = 20_000, sides=SCALABILITY_SIDES
) -> dict:
    """Table I: case 2's task on refined maps; episodes, steps and seconds until the greedy
    policy reaches 0.99·Pmax (robust recipe), beside the paper's numbers; and, to tell
    learning from the objective apart, the exact probability of the exact optimum of the
    same discounted objective and how likely the learned policy walks into a cell that
    may carry Obs."""
    return scalability_report([scalability_side(s, seed, episodes) for s in sides], seed, episodes)


def scalability_report(parts: list[dict], seed: int, episodes: int) -> dict:
    """The Table I section from its rows (:func:`scalability_side`), in order."""
    rows = [p["row"] for p in parts]
    curves = [p["curve"] for p in parts]
    md = [
        "## Scalability (Table I): refined case-2 maps",
        "",
        f"The robust Q-learning recipe (the model-based learner is below), seed "
        f"{seed}, budget {episodes} episodes, stop at "
        "0.99·Pmax; episode length τ = 100 × the refinement factor (the paper does not "
        'say). "Discounted optimum P": exact satisfaction probability of the exact '
        "optimum of the discounted objective the learner maximises (same r_F, γ_F). "
        'Where the final greedy policy\'s probability goes: "P(Obs cell)" that it '
        'ever enters a cell that may carry Obs, "P(violated)" that it ever sees Obs '
        '(the task is then lost at a finite point), "P(loop)" that it instead ends '
        "up circling forever without visiting every base.",
        "",
        "| grid | MDP states (paper) | EP-MDP states | Pmax | paper: steps to converge "
        "| τ | episodes | steps | seconds | exact P reached | stop | discounted optimum P "
        "| P(Obs cell) | P(violated) | P(loop) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|",
    ]
    md += [p["line"] for p in parts]
    if any(r["best_probability"] < 0.99 * r["pmax"] for r in rows):
        md += [
            "",
            "Where the learned policy falls short, the objective is not to blame: its "
            "exact optimum satisfies the task with the probability shown. Either the "
            "policy takes routes next to cells that may carry Obs, where a sideways slip "
            "risks the task a little on every round (over an infinite run that makes the "
            "probability 0; the Q-values of the safe and the risky route differ by about "
            "that small risk, less than the estimation noise after this budget), or, on "
            "the larger maps, the value of the far bases has not propagated back yet and "
            "the greedy policy circles without reaching them.",
        ]
    md += [
        "",
        "The model-based learner (`--recipe model-based`) on the same maps, online from "
        "the start state with the model as a simulator only (no verification), its "
        "returned policy scored exactly afterwards; the certificate is its own, from "
        "its samples alone (confidence 0.95, every non-zero probability assumed >= "
        "0.01; ltlrl.certificate).",
        "",
        "| grid | Pmax | steps | seconds | exact P of its policy | certified P >= "
        "| certified Pmax <= | stop |",
        "|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        m = r["model_based"]
        md.append(
            f"| {r['side']} × {r['side']} | {r['pmax']:.4g} | {m['steps']:,} | "
            f"{m['seconds']:.2f} | {m['probability']:.4g} | "
            f"{'–' if m['lower_bound'] is None else format(m['lower_bound'], '.4g')} | "
            f"{'–' if m['upper_bound'] is None else format(m['upper_bound'], '.4g')} | "
            f"{m['stop_reason']} |"
        )
    md.append("")
    return {"markdown": "\n".join(md), "rows": rows, "curves": curves}


def _run_part(name: str, side: int | None, out: Path, kwargs: dict) -> tuple[dict, float]:
    """One independent part of :func:`reproduce` (module level: picklable for --jobs):
    a case, or one row of the scalability table. Returns its result and seconds."""
    t0 = time.perf_counter()
    if side is not None:
        result = scalability_side(side, **kwargs)
    elif name == "example1":
        result = reproduce_example1(out, **kwargs)
    elif name == "case1":
        result = reproduce_case1(out, **kwargs)
    elif name in ("case2", "case3"):
        result = reproduce_label_case(name, out, **kwargs)
    elif name == "office":
        result = reproduce_office(out, **kwargs)
    elif name == "reward-density":
        result = reproduce_reward_density(out, **kwargs)
    else:
        raise ValueError(f"no case {name!r}")
    return result, time.perf_counter() - t0


def reproduce(
    cases,
    out: str | Path,
    *,
    seed: int = 0,
    episodes: int | None = None,
    jobs: int = 1,
    ray: str | None = None,
    status=None,
) -> Path:
    """Run the named cases, write figures and ``report.md`` into ``out``; return the report.

    Every independent part (each case, each row of the scalability table) runs in one of
    ``jobs`` processes; the report is the same whatever ``jobs`` is. ``ray`` (an address,
    "auto" or "local") runs reward-density's sweep on Ray instead. ``status`` (a
    :class:`ltlrl.progress.Status`) is told what runs."""
    from ltlrl.progress import Status

    status = status if status is not None else Status(enabled=False)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    parts: list[tuple[str, int | None, dict]] = []
    for name in cases:
        kwargs: dict[str, Any] = {"seed": seed}
        if episodes is not None:
            kwargs["episodes"] = episodes
        if name == "scalability":
            parts += [(name, side, kwargs) for side in SCALABILITY_SIDES]
        else:
            parts.append((name, None, kwargs))
    for name, _, kwargs in parts:
        if name == "reward-density":
            kwargs["ray"] = ray
            if len(parts) == 1:
                kwargs["jobs"] = jobs  # its 200 runs are the only parallel work

    def label(part) -> str:
        name, side, _ = part
        return name if side is None else f"{name} {side} x {side}"

    results: list = [None] * len(parts)
    t_start = time.perf_counter()
    if jobs > 1 and len(parts) > 1:
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = {pool.submit(_run_part, n, s, out, k): i for i, (n, s, k) in enumerate(parts)}
            status.phase(f"reproduce: {len(parts)} parts on {jobs} processes")
            for done, future in enumerate(as_completed(futures), start=1):
                results[futures[future]] = future.result()
                running = [label(parts[futures[f]]) for f in futures if not f.done()]
                status.phase(
                    f"reproduce: {done} of {len(parts)} parts done"
                    + (
                        f", running {', '.join(running[:3])}" + (" ..." if len(running) > 3 else "")
                        if running
                        else ""
                    )
                )
    else:
        for i, part in enumerate(parts):
            status.phase(f"reproduce: {label(part)} ({i + 1} of {len(parts)})")
            results[i] = _run_part(part[0], part[1], out, part[2])
    wall = time.perf_counter() - t_start
    status.phase("reproduce: figures and report")
    sections = ["# ltlrl: the paper's results, reproduced", ""]
    curves = []
    timing: dict[str, float] = {}
    for name in cases:
        mine = [i for i, p in enumerate(parts) if p[0] == name]
        timing[name] = sum(results[i][1] for i in mine)
        if name == "scalability":
            kwargs = parts[mine[0]][2]
            result = scalability_report(
                [results[i][0] for i in mine], kwargs["seed"], kwargs.get("episodes", 20_000)
            )
        else:
            result = results[mine[0]][0]
        sections.append(result["markdown"])
        curves += result.get("curves", [])
    if curves:
        fig = plots.curves_figure(
            curves,
            title="exact probability of the greedy policy at checkpoints, against Pmax (dashed)",
        )
        plots.save(fig, out / "learning_curves")
        sections += [
            "## Learning curves",
            "",
            "Exact satisfaction probability of the greedy policy at each checkpoint "
            "(the learning curve against Pmax), for every case above.",
            "",
            "![learning curves](learning_curves.png)",
            "",
        ]
    sections += ["## Run time", "", "| case | seconds |", "|---|---:|"]
    sections += [f"| {name} | {sec:.1f} |" for name, sec in timing.items()]
    sections += [f"| total | {sum(timing.values()):.1f} |"]
    if jobs > 1 and len(parts) > 1:
        sections += [f"| wall clock, {jobs} processes | {wall:.1f} |"]
    sections.append("")
    report = write_text(out / "report.md", "\n".join(sections) + "\n")
    status.clear()
    return report
