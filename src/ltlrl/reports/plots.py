"""Pictures of results: value heat maps with policy arrows and trajectories on grid
worlds, state graphs with a policy's flow, learning curves. Headless (Agg), no LaTeX;
every figure is saved as PNG and SVG.

Grid coordinates are (row, col) with row 0 at the top, as everywhere in ltlrl; the axes
say so.
"""

from __future__ import annotations

import io
import textwrap
from collections.abc import Callable
from pathlib import Path
from typing import IO

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ltlrl.atomic import atomic_write  # noqa: E402
from ltlrl.errors import ReportError  # noqa: E402
from ltlrl.models.plmdp import PLMDP, GridInfo  # noqa: E402

#: Arrow of each move action: the grid worlds' N, S, E, W and Gymnasium toy-text's
#: UP, DOWN, RIGHT, LEFT (FrozenLake, CliffWalking).
_ARROWS = {
    "N": (0, -0.3),
    "S": (0, 0.3),
    "E": (0.3, 0),
    "W": (-0.3, 0),
    "UP": (0, -0.3),
    "DOWN": (0, 0.3),
    "RIGHT": (0.3, 0),
    "LEFT": (-0.3, 0),
}
#: Colours of the propositions the task avoids (hazards) and of the others.
_HAZARD_COLOURS = ("#d62728", "#ff7f0e", "#8c564b", "#e377c2")
_GOAL_COLOURS = ("#2ca02c", "#1f77b4", "#9467bd", "#17becf", "#bcbd22", "#7f7f7f")


def _grid(model: PLMDP) -> GridInfo:
    """The model's grid (ReportError for a model that is not a grid world)."""
    if model.grid is None:
        raise ReportError("this model is not a grid world")
    return model.grid


def cell_grid(model: PLMDP, values) -> np.ndarray:
    """Per-state values as a rows × cols array (NaN on obstacles)."""
    g = _grid(model)
    if g is None:
        raise ReportError("this model is not a grid world")
    out = np.full((g.rows, g.cols), np.nan)
    out[g.cell_row, g.cell_col] = np.asarray(values, dtype=float)
    return out


def prop_probabilities(model: PLMDP) -> dict[str, np.ndarray]:
    """Per proposition, the probability that each cell's label holds it (rows x cols;
    0 on obstacles and where it never holds); propositions that never hold left out."""
    g = _grid(model)
    owner = np.repeat(np.arange(model.num_states), np.diff(model.label_ptr))
    out = {}
    for i, prop in enumerate(model.props):
        has = (np.asarray(model.label_set) >> i & 1).astype(bool)
        per_state = np.bincount(
            owner[has], weights=model.label_prob[has], minlength=model.num_states
        )
        if per_state.any():
            grid = np.zeros((g.rows, g.cols))
            grid[g.cell_row, g.cell_col] = per_state
            out[prop] = grid
    return out


def avoided_props(task) -> set[str]:
    """The propositions the task avoids: ``p`` with ``G !p`` in its negation normal form
    (its hazards, drawn in warm colours; the others are its goals and triggers)."""
    from ltlrl.logic.formula import AP, GLOBALLY, NOT
    from ltlrl.logic.nnf import nnf
    from ltlrl.logic.parser import parse

    return {
        str(g.children[0].children[0].name)
        for g in nnf(parse(task)).subformulas()
        if g.kind == GLOBALLY and g.children[0].kind == NOT and g.children[0].children[0].kind == AP
    }


def prop_colours(model: PLMDP, task=None) -> dict[str, str]:
    """A colour for each proposition the task mentions (every one without a task): warm
    for those it avoids (hazards, :func:`avoided_props`), cool for the others."""
    avoid = avoided_props(task) if task is not None else set()
    shown = set(_atoms(task)) if task is not None else set(model.props)
    hazard, goal = iter(_HAZARD_COLOURS * 4), iter(_GOAL_COLOURS * 4)
    return {p: next(hazard) if p in avoid else next(goal) for p in model.props if p in shown}


def _atoms(task) -> tuple[str, ...]:
    from ltlrl.logic.parser import parse

    return parse(task).atoms()


def _mark_props(ax, model: PLMDP, task=None) -> None:
    """Outline every proposition's cells in its colour, with a legend: where the goals
    and hazards are on a grid too big for text in the cells."""
    from matplotlib.lines import Line2D

    colours = prop_colours(model, task)
    handles: list = []
    for prop, grid in prop_probabilities(model).items():
        if prop not in colours:
            continue
        ax.contour(
            (grid > 0).astype(float),
            levels=[0.5],
            colors=[colours[prop]],
            linewidths=1.4,
            origin="upper",
            extent=(-0.5, grid.shape[1] - 0.5, grid.shape[0] - 0.5, -0.5),
        )
        handles.append(Line2D([], [], color=colours[prop], linewidth=2, label=prop))
    if handles:
        ax.legend(
            handles=handles,
            loc="upper right",
            fontsize=7,
            framealpha=0.85,
            title="labels",
            title_fontsize=7,
        )


def fit_title(text: str, width_inches: float, fontsize: float) -> str:
    """``text`` wrapped so that no line is wider than ``width_inches`` at ``fontsize``
    (about 0.55 em per character): titles of side-by-side panels do not overlap."""
    chars = max(12, int(width_inches * 72 / (0.55 * fontsize)))
    return "\n".join(textwrap.fill(line, chars) for line in text.split("\n"))


def _cell_labels(model: PLMDP) -> dict[tuple[int, int], str]:
    """Short text per cell: propositions with their probability (1 omitted)."""
    g = _grid(model)
    text = {}
    for s in range(model.num_states):
        sets, probs = model.labels(s)
        p_prop: dict[str, float] = {}
        for m, p in zip(sets.tolist(), probs.tolist()):
            for i, prop in enumerate(model.props):
                if m >> i & 1:
                    p_prop[prop] = p_prop.get(prop, 0.0) + p
        parts = [name if p >= 1 - 1e-12 else f"{name} {p:.2g}" for name, p in p_prop.items()]
        if parts:
            text[(int(g.cell_row[s]), int(g.cell_col[s]))] = "\n".join(parts)
    return text


#: Largest side of one grid panel, in inches (a 300 x 300 grid stays a readable figure).
MAX_PANEL_INCHES = 8.0
#: Cells per side above which arrows are drawn for blocks of cells (majority action).
MAX_ARROWS_PER_SIDE = 40
#: Cells in the grid up to which each cell gets its text (propositions, value).
MAX_TEXT_CELLS = 100


def cell_inches(model: PLMDP) -> float:
    """The side of one cell in inches: 1.1 for small grids, smaller for big ones so that
    a panel is at most :data:`MAX_PANEL_INCHES` wide and high."""
    g = _grid(model)
    return min(1.1, MAX_PANEL_INCHES / max(g.rows, g.cols, 1))


def panel_size(model: PLMDP) -> tuple[float, float]:
    """(width, height) in inches of one grid panel, axes and colour bar included."""
    c = cell_inches(model)
    g = _grid(model)
    return c * g.cols + 1.5, c * g.rows + 0.8


def text_colours(rgba: np.ndarray) -> np.ndarray:
    """Black or white per colour, whichever reads better on it (relative luminance)."""
    rgb = np.asarray(rgba, dtype=float)[..., :3]
    lum = 0.2126 * rgb[..., 0] + 0.7152 * rgb[..., 1] + 0.0722 * rgb[..., 2]
    return np.where(lum > 0.45, "black", "white")


def _block_actions(model: PLMDP, actions, block: int):
    """Majority action of every ``block`` x ``block`` block of cells: (rows, cols, names)
    at the blocks' centres. Cells without an action (``""``) do not vote; a block with
    no action gets none."""
    g = _grid(model)
    acts = np.array([str(a) for a in actions], dtype=object)
    has = acts != ""
    br = np.asarray(g.cell_row)[has] // block
    bc = np.asarray(g.cell_col)[has] // block
    names = sorted(set(acts[has].tolist()))
    if not names:
        return np.zeros(0), np.zeros(0), []
    code = {n: i for i, n in enumerate(names)}
    nb_c = -(-g.cols // block)
    cell = br * nb_c + bc
    votes = np.zeros((int(cell.max()) + 1, len(names)), dtype=np.int64)
    np.add.at(votes, (cell, np.array([code[a] for a in acts[has]])), 1)
    used = np.nonzero(votes.sum(axis=1))[0]
    rows = (used // nb_c) * block + (block - 1) / 2
    cols = (used % nb_c) * block + (block - 1) / 2
    return rows, cols, [names[i] for i in votes[used].argmax(axis=1)]


def _draw_actions(ax, model: PLMDP, actions) -> int:
    """Arrows (one collection), R as dots, automaton jumps as ε; for a big grid one
    arrow per block of cells (its majority action). Returns the block side."""
    g = _grid(model)
    block = max(1, -(-max(g.rows, g.cols) // MAX_ARROWS_PER_SIDE))
    if block == 1:
        rows, cols = np.asarray(g.cell_row, float), np.asarray(g.cell_col, float)
        listed = [str(a) for a in actions]
    else:
        rows, cols, listed = _block_actions(model, actions, block)
    names = np.array(listed, dtype=object)
    move = np.array([n in _ARROWS for n in names], dtype=bool)
    if move.any():
        d = np.array([_ARROWS[n] for n in names[move]], dtype=float) / 0.3 * 0.7 * block
        ax.quiver(
            cols[move] - d[:, 0] / 2,
            rows[move] - d[:, 1] / 2,
            d[:, 0],
            d[:, 1],
            angles="xy",
            scale_units="xy",
            scale=1,
            color="red",
            width=min(0.006, max(0.0025, 0.03 / max(g.rows, g.cols))),
            headwidth=3.5,
            headlength=3.5,
            headaxislength=3,
            zorder=3,
        )
    rest = np.asarray(names == "R", dtype=bool)
    if rest.any():
        ax.scatter(cols[rest], rows[rest], s=12 if block == 1 else 6, color="red", zorder=3)
    jump = np.array([n.startswith("eps") for n in names], dtype=bool)
    if jump.any():
        if block == 1 and jump.sum() <= MAX_TEXT_CELLS:
            for r, c in zip(rows[jump], cols[jump]):
                ax.text(c, r, "ε", color="red", fontsize=14, ha="center", va="center")
        else:
            ax.scatter(cols[jump], rows[jump], marker="x", s=10, color="red", zorder=3)
    return block


def grid_figure(
    model: PLMDP,
    values,
    actions=None,
    *,
    title: str = "",
    vmin: float = 0.0,
    vmax: float = 1.0,
    ax=None,
    colorbar: bool = True,
    show_values: bool = True,
    cmap: str = "viridis",
    text_color: str | None = None,
    missing: str = "",
    missing_color: str = "0.82",
    task=None,
):
    """Heat map of ``values`` per state; ``actions`` (one name per state) as arrows,
    R as a dot, an automaton jump as ε; on small grids the cells' propositions and
    values written in (black or white, whichever reads on the cell; ``text_color``
    forces one). NaN values are drawn in ``missing_color``, and ``missing`` (e.g. "never
    learned from") says in the title what they are. Fast at any size: one image, one
    arrow collection (per block of cells on big grids), no per-cell text beyond
    :data:`MAX_TEXT_CELLS` cells, and panels capped at :data:`MAX_PANEL_INCHES`."""
    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=panel_size(model))
    else:
        fig = ax.figure
    grid = cell_grid(model, values)
    g = _grid(model)
    colormap = plt.get_cmap(cmap).with_extremes(bad=missing_color)
    shown = np.ma.masked_invalid(grid)
    img = ax.imshow(
        shown, cmap=colormap, vmin=vmin, vmax=vmax, origin="upper", interpolation="nearest"
    )
    if len(g.obstacles):  # one image layer, not a patch per cell
        walls = np.zeros((g.rows, g.cols, 4))
        rr, cc = np.asarray(g.obstacles, dtype=np.int64).T
        walls[rr, cc] = (0.3, 0.3, 0.3, 1.0)
        ax.imshow(walls, origin="upper", interpolation="nearest")
    small = g.rows * g.cols <= MAX_TEXT_CELLS
    if small:
        norm = plt.Normalize(vmin, vmax)
        colours = text_colours(colormap(norm(np.nan_to_num(grid, nan=vmin))))
        colours[np.isnan(grid)] = "black"

        def colour(r, c):
            return text_color or colours[r, c]

        for (r, c), text in _cell_labels(model).items():
            ax.text(c - 0.45, r - 0.45, text, fontsize=7, color=colour(r, c), va="top", ha="left")
        for s in range(model.num_states if show_values else 0):
            r, c = int(g.cell_row[s]), int(g.cell_col[s])
            ax.text(
                c + 0.45,
                r + 0.45,
                "–" if np.isnan(grid[r, c]) else f"{grid[r, c]:.2f}",
                fontsize=7,
                color=colour(r, c),
                ha="right",
                va="bottom",
            )
    block = 1
    if actions is not None:
        block = _draw_actions(ax, model, actions)
    step = max(1, -(-max(g.rows, g.cols) // 20))  # at most about 20 ticks per axis
    ax.set_xticks(range(0, g.cols, step))
    ax.set_yticks(range(0, g.rows, step))
    ax.set_xlabel("col")
    ax.set_ylabel("row (row 0 at the top)")
    if not small:
        _mark_props(ax, model, task)
    ax.set_xlim(-0.5, g.cols - 0.5)  # the grid, not what arrows or outlines reach
    ax.set_ylim(g.rows - 0.5, -0.5)
    notes = []
    if block > 1:
        notes.append(f"arrows: majority action per {block} x {block} cells")
    if missing and np.isnan(grid[g.cell_row, g.cell_col]).any():
        notes.append(f"grey: {missing}")
    size = 10 if notes else 12
    width = ax.get_position().width * fig.get_size_inches()[0]
    ax.set_title(fit_title(title + "".join(f"\n({n})" for n in notes), width, size), fontsize=size)
    if colorbar:
        fig.colorbar(img, ax=ax, fraction=0.046, pad=0.04)
    return fig


def _window(centre: float, half: float, n: int) -> tuple[float, float]:
    """[centre - half, centre + half] moved (not shrunk) to lie within cells 0..n-1."""
    lo, hi = centre - half, centre + half
    if lo < -0.5:
        lo, hi = -0.5, hi + (-0.5 - lo)
    if hi > n - 0.5:
        lo, hi = max(-0.5, lo - (hi - (n - 0.5))), n - 0.5
    return lo, hi


def trajectory_figure(
    model: PLMDP, states, *, title: str = "", ax=None, task=None, legend: bool = True
):
    """A path of MDP states over the map: the cells of each proposition of ``task``
    (every one without a task) filled in its colour with the opacity of its probability
    (hazards, :func:`avoided_props`, in warm colours; a legend names them), walls dark;
    the path through the cells' centres, an arrow per move coloured from the first step
    to the last, a ring where it stays; the start and the end marked. On a big grid the
    view is the path's neighbourhood."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=panel_size(model))
    else:
        fig = ax.figure
    g = _grid(model)
    ax.imshow(np.ones((g.rows, g.cols, 3)), origin="upper", interpolation="nearest")
    colours = prop_colours(model, task)
    avoid = avoided_props(task) if task is not None else set()
    handles: list = []
    for prop, grid in prop_probabilities(model).items():
        if prop not in colours:
            continue
        layer = np.zeros((g.rows, g.cols, 4))
        layer[..., :3] = matplotlib.colors.to_rgb(colours[prop])
        layer[..., 3] = 0.15 + 0.6 * grid * (grid > 0)  # faint for unlikely, solid for sure
        layer[grid <= 0, 3] = 0.0
        ax.imshow(layer, origin="upper", interpolation="nearest")
        lo, hi = grid[grid > 0].min(), grid.max()
        prob = f"{hi:.2g}" if abs(hi - lo) < 1e-12 else f"{lo:.2g}–{hi:.2g}"
        kind = " (avoid)" if prop in avoid else ""
        handles.append(Patch(color=colours[prop], alpha=0.7, label=f"{prop}{kind}: p {prob}"))
        if g.rows * g.cols <= MAX_TEXT_CELLS:  # the probability, where a reader looks
            for r, c in zip(*np.nonzero(grid > 0)):
                p = grid[r, c]
                text = prop if p >= 1 - 1e-12 else f"{prop} {p:.2g}"
                ax.text(c, r - 0.3, text, ha="center", va="center", fontsize=8, zorder=3)
    if len(g.obstacles):
        walls = np.zeros((g.rows, g.cols, 4))
        rr, cc = np.asarray(g.obstacles, dtype=np.int64).T
        walls[rr, cc] = (0.3, 0.3, 0.3, 1.0)
        ax.imshow(walls, origin="upper", interpolation="nearest")
        handles.append(Patch(color="0.3", label="wall"))
    states = np.asarray(states, dtype=np.int64)
    rows = np.asarray(g.cell_row)[states].astype(float)
    cols = np.asarray(g.cell_col)[states].astype(float)
    dr, dc = np.diff(rows), np.diff(cols)
    moved = (dr != 0) | (dc != 0)
    n = max(len(states) - 1, 1)
    order = np.arange(len(states) - 1) / n
    cmap = plt.get_cmap("plasma")
    if moved.any():
        ax.quiver(
            cols[:-1][moved],
            rows[:-1][moved],
            dc[moved],
            dr[moved],
            order[moved],
            cmap=cmap,
            clim=(0, 1),
            angles="xy",
            scale_units="xy",
            scale=1,
            width=min(0.008, max(0.003, 0.12 / max(g.rows, g.cols))),
            headwidth=4,
            headlength=5,
            headaxislength=4.5,
            zorder=4,
        )
    stay = ~moved
    if stay.any():
        ax.scatter(
            cols[:-1][stay],
            rows[:-1][stay],
            s=120,
            facecolors="none",
            edgecolors=cmap(order[stay]),
            linewidths=1.5,
            zorder=4,
        )
    ax.plot(cols[0], rows[0], "o", color="lime", markersize=12, markeredgecolor="black", zorder=5)
    ax.plot(cols[-1], rows[-1], "X", color="black", markersize=10, zorder=5)
    handles += [
        Line2D(
            [], [], marker="o", color="lime", markeredgecolor="black", linestyle="", label="start"
        ),
        Line2D([], [], marker="X", color="black", linestyle="", label="end"),
        Line2D([], [], color=cmap(0.1), marker=">", label="move (dark: early, yellow: late)"),
    ]
    if max(g.rows, g.cols) <= MAX_ARROWS_PER_SIDE:
        ax.set_xticks(np.arange(-0.5, g.cols, 1), minor=True)
        ax.set_yticks(np.arange(-0.5, g.rows, 1), minor=True)
        ax.grid(True, which="minor", color="0.8", linewidth=0.5)
        ax.tick_params(which="minor", length=0)
        ax.set_xlim(-0.5, g.cols - 0.5)
        ax.set_ylim(g.rows - 0.5, -0.5)
        note = ""
    else:  # the path's neighbourhood, square, inside the grid
        half = max(8.0, 0.6 * max(np.ptp(rows), np.ptp(cols)) + 3)
        lo_r, hi_r = _window((rows.min() + rows.max()) / 2, half, g.rows)
        lo_c, hi_c = _window((cols.min() + cols.max()) / 2, half, g.cols)
        ax.set_xlim(lo_c, hi_c)
        ax.set_ylim(hi_r, lo_r)
        note = f"\n(the path's neighbourhood of the {g.rows} x {g.cols} grid)"
    step = max(1, -(-int(ax.get_xlim()[1] - ax.get_xlim()[0]) // 20))
    lo_c, hi_c = int(np.ceil(ax.get_xlim()[0])), int(ax.get_xlim()[1])
    lo_r, hi_r = int(np.ceil(ax.get_ylim()[1])), int(ax.get_ylim()[0])
    ax.set_xticks(range(lo_c, hi_c + 1, step))
    ax.set_yticks(range(lo_r, hi_r + 1, step))
    ax.set_xlabel("col")
    ax.set_ylabel("row (row 0 at the top)")
    width = ax.get_position().width * fig.get_size_inches()[0]
    ax.set_title(fit_title(title + note, width, 11), fontsize=11)
    if not legend:
        return fig
    ax.legend(
        handles=handles,
        loc="upper left",
        bbox_to_anchor=(1.01, 1),
        fontsize=8,
        frameon=False,
        borderaxespad=0,
    )
    return fig


def learning_curve_figure(
    episodes, probabilities, pmax: float | None, *, title: str = "", values=None
):
    """Exact probability of the greedy policy at checkpoints, with the Pmax line, and
    optionally the estimate U(x0) per episode."""
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.step(
        episodes,
        probabilities,
        where="post",
        marker="o",
        markersize=3,
        zorder=3,
        label="exact P(greedy policy)",
    )
    if values is not None:
        ax.plot(
            np.arange(1, len(values) + 1),
            values,
            color="0.5",
            linewidth=0.8,
            label="U(x0) (estimate)",
        )
    if pmax is not None:
        ax.axhline(
            pmax, color="red", linestyle="--", linewidth=1, zorder=1, label=f"Pmax = {pmax:.4g}"
        )
    ax.set_xlabel("episode")
    ax.set_ylabel("probability")
    ax.set_ylim(-0.03, 1.08)
    ax.set_title(textwrap.fill(title, 70), fontsize=10 if len(title) > 50 else 12)
    ax.legend(loc="center right", fontsize=8)
    fig.tight_layout()
    return fig


def plan_curve_figure(
    samples,
    estimate,
    lower,
    upper,
    pmax: float | None,
    *,
    policy_probability: float | None = None,
    title: str = "",
):
    """The model-based learner's learning curve: per plan round, against the samples so
    far, the estimate's Pmax U(x0) and the certificate of the plan from those samples (a
    lower bound on its probability, an upper bound on Pmax, the band between them), with
    the true Pmax and the final policy's exact probability when known."""
    fig, ax = plt.subplots(figsize=(6, 3.5))
    x = np.asarray(samples, dtype=float)
    lo, up = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    ax.fill_between(x, lo, up, step="post", color="tab:green", alpha=0.15, linewidth=0)
    ax.step(
        x,
        up,
        where="post",
        color="tab:green",
        linestyle="--",
        marker="v",
        markersize=4,
        label="certified upper bound on Pmax",
    )
    ax.step(
        x,
        lo,
        where="post",
        color="tab:green",
        marker="^",
        markersize=4,
        label="certified lower bound on P(plan)",
    )
    ax.step(
        x,
        estimate,
        where="post",
        color="tab:blue",
        marker="o",
        markersize=3,
        label="U(x0): the estimate's Pmax",
    )
    if pmax is not None:
        ax.axhline(
            pmax, color="red", linestyle=":", linewidth=1, zorder=1, label=f"Pmax = {pmax:.4g}"
        )
    if policy_probability is not None:
        ax.plot(
            x[-1:],
            [policy_probability],
            "*",
            color="black",
            markersize=9,
            zorder=4,
            label=f"exact P of the final policy = {policy_probability:.4g}",
        )
    ax.set_xscale("log" if len(x) > 1 and x.max() > 20 * max(x.min(), 1) else "linear")
    if ax.get_xscale() == "linear":
        ax.set_xlim(left=0)
    ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:,.0f}"))
    ax.set_xlabel("samples (simulator steps)")
    ax.set_ylabel("probability")
    ax.set_ylim(-0.03, 1.08)
    ax.set_title(textwrap.fill(title, 70), fontsize=10 if len(title) > 50 else 12)
    ax.legend(loc="center left", fontsize=7)
    fig.tight_layout()
    return fig


def graph_figure(
    model: PLMDP,
    flow,
    *,
    positions: dict[str, tuple[float, float]] | None = None,
    node_values=None,
    value_label: str = "",
    title: str = "",
    highlight: tuple[str, ...] = (),
    ax=None,
):
    """A PL-MDP drawn as a graph of its states: every possible move as a thin grey line,
    and ``flow[s, s']`` (e.g. expected moves under a policy) as arrows whose width grows
    with it; nodes coloured by ``node_values`` (0-1), ``highlight`` nodes outlined red.
    ``positions`` maps state names to (x, y); default: a circle."""
    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=(7.5, 5))
    else:
        fig = ax.figure
    n = model.num_states
    names = model.state_names
    if positions is None:
        angle = 2 * np.pi * np.arange(n) / max(n, 1)
        positions = {names[s]: (float(np.cos(angle[s])), float(np.sin(angle[s]))) for s in range(n)}
    xy = np.array([positions[name] for name in names], dtype=float)
    flow = np.asarray(flow, dtype=float)
    for s in range(n):
        for c in model.choices(s):
            for t in model.successors(c)[0].tolist():
                if t != s:
                    ax.plot(*zip(xy[s], xy[t]), color="0.85", linewidth=1, zorder=1)
    top = flow.max() if flow.size and flow.max() > 0 else 1.0
    for s, t in zip(*np.nonzero(flow > 1e-9 * top)):
        if s == t:
            continue
        width = 0.8 + 5.0 * flow[s, t] / top
        ax.annotate(
            "",
            xy=xy[t],
            xytext=xy[s],
            zorder=2,
            arrowprops=dict(
                arrowstyle="-|>",
                color="tab:blue",
                lw=width,
                shrinkA=16,
                shrinkB=16,
                mutation_scale=12,
                connectionstyle="arc3,rad=0.12",
                alpha=0.8,
            ),
        )
    vals = np.zeros(n) if node_values is None else np.asarray(node_values, dtype=float)
    cmap = plt.get_cmap("viridis")
    for s in range(n):
        edge = "red" if names[s] in highlight else "black"
        ax.scatter(
            *xy[s],
            s=900,
            color=cmap(float(np.clip(vals[s], 0, 1))),
            zorder=3,
            edgecolors=edge,
            linewidths=2.5 if names[s] in highlight else 1,
        )
        ax.text(
            *xy[s],
            names[s],
            ha="center",
            va="center",
            fontsize=9,
            zorder=4,
            color="white" if vals[s] < 0.6 else "black",
            fontweight="bold",
        )
    pad = 0.6
    ax.set_xlim(xy[:, 0].min() - pad, xy[:, 0].max() + pad)
    ax.set_ylim(xy[:, 1].min() - pad, xy[:, 1].max() + pad)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title(title)
    if node_values is not None:
        sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(0, 1))
        fig.colorbar(sm, ax=ax, fraction=0.035, pad=0.02, label=value_label)
    return fig


def curves_figure(curves, *, title: str = "", columns: int = 3):
    """Several learning curves, one panel each, episodes on a log axis: ``curves`` is a
    list of (label, episodes, exact probabilities at those checkpoints, Pmax[, U(x0) per
    episode])."""
    k = max(len(curves), 1)
    cols = min(columns, k)
    rows = -(-k // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 2.7 * rows + 0.6), squeeze=False)
    for ax, (label, episodes, probs, pmax, *rest) in zip(axes.flat, curves):
        values = rest[0] if rest else None
        if values is not None and len(values):
            ax.plot(
                np.arange(1, len(values) + 1),
                values,
                color="0.55",
                linewidth=0.8,
                label="U(x0), the learner's estimate",
            )
        if len(episodes):
            ax.step(
                episodes,
                probs,
                where="post",
                marker="o",
                markersize=3,
                label="exact P of the greedy policy",
            )
        if pmax is not None:
            ax.axhline(pmax, color="red", linestyle="--", linewidth=1, label="Pmax")
            ax.text(
                0.02,
                pmax - 0.03,
                f"Pmax = {pmax:.4g}",
                transform=ax.get_yaxis_transform(),
                color="red",
                fontsize=7,
                va="top",
            )
        ax.set_xscale("log")
        ax.set_ylim(-0.03, 1.08)
        ax.set_xlabel("episode (log scale)")
        ax.set_ylabel("probability")
        ax.set_title(label, fontsize=10)
    for ax in list(axes.flat)[len(curves) :]:
        ax.axis("off")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=8, frameon=False)
    if title:
        fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    return fig


def _writer(data: bytes) -> Callable[[IO[bytes]], object]:
    return lambda fh: fh.write(data)


def save(fig, stem: str | Path) -> list[Path]:
    """Write ``stem.png`` and ``stem.svg`` atomically and close the figure."""
    stem = Path(stem)
    written = []
    for ext in ("png", "svg"):
        buf = io.BytesIO()
        fig.savefig(buf, format=ext, dpi=130, bbox_inches="tight")
        data = buf.getvalue()
        written.append(atomic_write(stem.with_suffix("." + ext), _writer(data)))
    plt.close(fig)
    return written
