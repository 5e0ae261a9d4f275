"""Figures for one ``ltlrl learn --out DIR`` result on a grid world (``ltlrl plot``)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ltlrl.atomic import write_text
from ltlrl.errors import ReportError
from ltlrl.reports import plots


def _read_csv(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def greedy_trajectory(product, choice, steps: int, seed: int = 0) -> list[int]:
    """MDP states visited by a memoryless policy (global choices per product state) in
    ``steps`` MDP moves from x0 on the exact EP-MDP (ε-actions are not counted)."""
    rng = np.random.default_rng(seed)
    x = int(rng.choice(product.init_states, p=product.init_probs))
    path = [int(product.state_s[x])]
    moves = 0
    while moves < steps:
        c = int(choice[x])
        lo, hi = product.trans_ptr[c], product.trans_ptr[c + 1]
        x = int(product.trans_next[lo + rng.choice(hi - lo, p=product.trans_prob[lo:hi])])
        if x == product.sink:
            break
        if product.choice_action[c] >= 0:
            path.append(int(product.state_s[x]))
            moves += 1
    return path


def start_cell_probabilities(model, product, choice) -> np.ndarray:
    """Exact probability that the memoryless ``choice`` (global choice per product state)
    satisfies the task when the run starts in MDP state s instead of the model's initial
    state: Σ_l p_L(s, l) · P(from (s, l, q0, F)), NaN where such a product state is not
    part of the (reachable) product."""
    from ltlrl.analysis import policy_state_probabilities

    q0 = product.automaton.initial
    full = (1 << product.acceptance_sets) - 1 if product.frontier else 0
    index = {}
    for x in np.nonzero((product.state_q == q0) & (product.state_T == full)
                        & (product.state_s >= 0))[0].tolist():
        index[(int(product.state_s[x]), int(product.state_label[x]))] = x
    starts = np.array(sorted(index.values()), dtype=np.int64)
    vals = policy_state_probabilities(product, choice, starts)
    out = np.full(model.num_states, np.nan)
    for s in range(model.num_states):
        sets, probs = model.labels(s)
        xs = [index.get((s, int(m))) for m in sets.tolist()]
        if all(x is not None for x in xs):
            out[s] = float(sum(p * vals[x] for p, x in zip(probs.tolist(), xs)))
    return out


def plot_run(run_dir: str | Path, *, model_path: str | None = None, steps: int = 25,
             seed: int = 0) -> list[Path]:
    """Heat maps (exact Pmax and learned U per start cell, greedy policy arrows), a
    ``steps``-step trajectory of the greedy policy, the learning curve and the automaton
    (DOT), written to ``run_dir/figures/``. Returns the files written."""
    from ltlrl.analysis import max_probability_each_state
    from ltlrl.learning.run_dir import read_run
    from ltlrl.models import load_model
    from ltlrl.product import build_product

    record = read_run(run_dir)
    run, summary = record.path, record.summary
    if model_path is None:
        model_path = record.model_path()
        if model_path is None:
            raise ReportError(f"the model file {summary['model']!r} recorded in "
                             f"{run / 'result.json'} is not here; give it with --model")
    model = load_model(model_path)
    if model.grid is None:
        raise ReportError(f"{summary['model']} is not a grid world; ltlrl plot draws grid worlds")
    spec = record.spec_for(model)
    aut = spec.automaton
    q, policy = record.q, record.policy
    out = run / "figures"
    written: list[Path] = []
    # Learned U and greedy action per start cell, at (s, l, q0, F) weighted by p_L(s, ·).
    u = np.zeros(model.num_states)
    actions = []
    for s in range(model.num_states):
        sets, probs = model.labels(s)
        best_label = int(sets[np.argmax(probs)])
        for m, p in zip(sets.tolist(), probs.tolist()):
            key = int(spec.encode(s, spec.label_index(m), aut.initial, spec.full_frontier))
            a, j = spec.num_actions(s, aut.initial)
            u[s] += p * float(q[key, :a + j].max())
        key = int(spec.encode(s, spec.label_index(best_label), aut.initial, spec.full_frontier))
        actions.append(spec.action_name(s, aut.initial, int(policy[key])))
    exact = max_probability_each_state(model, aut)
    product = build_product(model, aut, frontier=spec.frontier)
    choice = spec.product_policy(product, policy)
    learned = start_cell_probabilities(model, product, choice)
    import matplotlib.pyplot as plt

    g = model.grid
    fig, axes = plt.subplots(1, 3, figsize=(3.3 * g.cols + 4, 1.1 * g.rows + 1))
    plots.grid_figure(model, exact, title="exact Pmax per start cell", ax=axes[0])
    hi = max(1e-9, float(np.nanmax(u)))
    plots.grid_figure(model, u, actions, title="learned U per start cell (estimate), "
                      "greedy policy", ax=axes[1], vmax=hi)
    plots.grid_figure(model, learned, ax=axes[2],
                      title="exact P of the learned policy per start cell")
    written += plots.save(fig, out / "values")
    # A trajectory of the greedy policy on the exact EP-MDP.
    path = greedy_trajectory(product, choice, steps, seed)
    fig = plots.trajectory_figure(model, path, title=f"{len(path) - 1}-step trajectory of the "
                                  "greedy policy")
    written += plots.save(fig, out / "trajectory")
    checks = _read_csv(run / "checkpoints.csv")
    curves = _read_csv(run / "curves.csv")
    if checks:
        ep = [int(r["episode"]) for r in checks]
        pr = [float(r["policy_probability"]) for r in checks]
        values = [float(r["value"]) for r in curves] if curves else None
        fig = plots.learning_curve_figure(ep, pr, summary.get("pmax"), values=values,
                                          title=summary["task"])
        written += plots.save(fig, out / "learning_curve")
    written.append(write_text(out / "automaton.dot", aut.to_dot()))
    return written
