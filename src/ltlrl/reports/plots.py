"""Pictures of results: value heat maps with policy arrows and trajectories on grid
worlds, state graphs with a policy's flow, learning curves. Headless (Agg), no LaTeX;
every figure is saved as PNG and SVG.

Grid coordinates are (row, col) with row 0 at the top, as everywhere in ltlrl; the axes
say so.
"""

from __future__ import annotations

import io
import textwrap
from pathlib import Path

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ltlrl.atomic import atomic_write  # noqa: E402
from ltlrl.errors import ReportError  # noqa: E402
from ltlrl.models.plmdp import PLMDP  # noqa: E402

_ARROWS = {"N": (0, -0.3), "S": (0, 0.3), "E": (0.3, 0), "W": (-0.3, 0)}


def cell_grid(model: PLMDP, values) -> np.ndarray:
    """Per-state values as a rows × cols array (NaN on obstacles)."""
    g = model.grid
    if g is None:
        raise ReportError("this model is not a grid world")
    out = np.full((g.rows, g.cols), np.nan)
    out[g.cell_row, g.cell_col] = np.asarray(values, dtype=float)
    return out


def _cell_labels(model: PLMDP) -> dict[tuple[int, int], str]:
    """Short text per cell: propositions with their probability (1 omitted)."""
    g = model.grid
    text = {}
    for s in range(model.num_states):
        sets, probs = model.labels(s)
        p_prop = {}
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
    g = model.grid
    return min(1.1, MAX_PANEL_INCHES / max(g.rows, g.cols, 1))


def panel_size(model: PLMDP) -> tuple[float, float]:
    """(width, height) in inches of one grid panel, axes and colour bar included."""
    c = cell_inches(model)
    return c * model.grid.cols + 1.5, c * model.grid.rows + 0.8


def text_colours(rgba: np.ndarray) -> np.ndarray:
    """Black or white per colour, whichever reads better on it (relative luminance)."""
    rgb = np.asarray(rgba, dtype=float)[..., :3]
    lum = 0.2126 * rgb[..., 0] + 0.7152 * rgb[..., 1] + 0.0722 * rgb[..., 2]
    return np.where(lum > 0.45, "black", "white")


def _block_actions(model: PLMDP, actions, block: int):
    """Majority action of every ``block`` x ``block`` block of cells: (rows, cols, names)
    at the blocks' centres. Cells without an action (``""``) do not vote; a block with
    no action gets none."""
    g = model.grid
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
    g = model.grid
    block = max(1, -(-max(g.rows, g.cols) // MAX_ARROWS_PER_SIDE))
    if block == 1:
        rows, cols = np.asarray(g.cell_row, float), np.asarray(g.cell_col, float)
        names = [str(a) for a in actions]
    else:
        rows, cols, names = _block_actions(model, actions, block)
    names = np.array(names, dtype=object)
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
    rest = names == "R"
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
    g = model.grid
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
    notes = []
    if block > 1:
        notes.append(f"arrows: majority action per {block} x {block} cells")
    if missing and np.isnan(grid[g.cell_row, g.cell_col]).any():
        notes.append(f"grey: {missing}")
    ax.set_title(title + "".join(f"\n({n})" for n in notes), fontsize=10 if notes else None)
    if colorbar:
        fig.colorbar(img, ax=ax, fraction=0.046, pad=0.04)
    return fig


def trajectory_figure(model: PLMDP, states, *, title: str = "", ax=None):
    """A path of MDP states drawn over the map of propositions."""
    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=panel_size(model))
    else:
        fig = ax.figure
    grid_figure(
        model,
        np.zeros(model.num_states),
        title=title,
        ax=ax,
        colorbar=False,
        show_values=False,
        cmap="Greys",
        text_color="black",
    )
    g = model.grid
    if max(g.rows, g.cols) <= MAX_ARROWS_PER_SIDE:
        ax.grid(True, color="0.85", linewidth=0.5)
    rows = g.cell_row[np.asarray(states)]
    cols = g.cell_col[np.asarray(states)]
    jitter = np.linspace(-0.15, 0.15, len(rows)) if len(rows) > 1 else np.zeros(1)
    ax.plot(cols + jitter, rows + jitter, "-o", color="orange", markersize=3, linewidth=1.5)
    ax.plot(cols[0], rows[0], "s", color="lime", markersize=9, markeredgecolor="black")
    ax.annotate(
        "start", (cols[0], rows[0]), xytext=(8, -10), textcoords="offset points", fontsize=7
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


def save(fig, stem: str | Path) -> list[Path]:
    """Write ``stem.png`` and ``stem.svg`` atomically and close the figure."""
    stem = Path(stem)
    written = []
    for ext in ("png", "svg"):
        buf = io.BytesIO()
        fig.savefig(buf, format=ext, dpi=130, bbox_inches="tight")
        data = buf.getvalue()
        written.append(atomic_write(stem.with_suffix("." + ext), lambda fh, d=data: fh.write(d)))
    plt.close(fig)
    return written
