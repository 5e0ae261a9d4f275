"""Pictures of grid-world results: value heat maps with policy arrows, trajectories,
learning curves. Headless (Agg), no LaTeX; every figure is saved as PNG and SVG.

Grid coordinates are (row, col) with row 0 at the top, as everywhere in ltlrl; the axes
say so.
"""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ltlrl.atomic import atomic_write  # noqa: E402
from ltlrl.models.plmdp import PLMDP  # noqa: E402

_ARROWS = {"N": (0, -0.3), "S": (0, 0.3), "E": (0.3, 0), "W": (-0.3, 0)}


def cell_grid(model: PLMDP, values) -> np.ndarray:
    """Per-state values as a rows × cols array (NaN on obstacles)."""
    g = model.grid
    if g is None:
        raise ValueError("this model is not a grid world")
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


def grid_figure(model: PLMDP, values, actions=None, *, title: str = "",
                vmin: float = 0.0, vmax: float = 1.0, ax=None, colorbar: bool = True,
                show_values: bool = True, cmap: str = "viridis", text_color: str = "white"):
    """Heat map of ``values`` per state; ``actions`` (one name per state) as arrows,
    R as a dot, an automaton jump as ε; the cells' propositions written in."""
    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=(1.1 * model.grid.cols + 1.5, 1.1 * model.grid.rows + 0.8))
    else:
        fig = ax.figure
    grid = cell_grid(model, values)
    img = ax.imshow(grid, cmap=cmap, vmin=vmin, vmax=vmax, origin="upper")
    g = model.grid
    for r, c in g.obstacles:
        ax.add_patch(plt.Rectangle((c - 0.5, r - 0.5), 1, 1, color="0.3", hatch="//"))
    small = g.rows * g.cols <= 100
    if small:
        for (r, c), text in _cell_labels(model).items():
            ax.text(c - 0.45, r - 0.45, text, fontsize=7, color=text_color, va="top",
                    ha="left")
        for s in range(model.num_states if show_values else 0):
            r, c = int(g.cell_row[s]), int(g.cell_col[s])
            ax.text(c + 0.45, r + 0.45, f"{grid[r, c]:.2f}", fontsize=7, color=text_color,
                    ha="right", va="bottom")
    if actions is not None:
        for s, a in enumerate(actions):
            r, c = int(g.cell_row[s]), int(g.cell_col[s])
            if a in _ARROWS:
                dx, dy = _ARROWS[a]
                ax.arrow(c - dx / 2, r - dy / 2, dx, dy, head_width=0.15, head_length=0.12,
                         length_includes_head=True, color="red")
            elif a == "R":
                ax.plot(c, r, "o", color="red", markersize=5)
            elif str(a).startswith("eps"):  # an automaton jump (ε-action)
                ax.text(c, r, "ε", color="red", fontsize=14, ha="center", va="center")
    ax.set_xticks(range(g.cols))
    ax.set_yticks(range(g.rows))
    ax.set_xlabel("col")
    ax.set_ylabel("row (row 0 at the top)")
    ax.set_title(title)
    if colorbar:
        fig.colorbar(img, ax=ax, fraction=0.046, pad=0.04)
    return fig


def trajectory_figure(model: PLMDP, states, *, title: str = "", ax=None):
    """A path of MDP states drawn over the map of propositions."""
    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=(1.1 * model.grid.cols + 1.5, 1.1 * model.grid.rows + 0.8))
    else:
        fig = ax.figure
    grid_figure(model, np.zeros(model.num_states), title=title, ax=ax, colorbar=False,
                show_values=False, cmap="Greys", text_color="black")
    ax.grid(True, color="0.85", linewidth=0.5)
    g = model.grid
    rows = g.cell_row[np.asarray(states)]
    cols = g.cell_col[np.asarray(states)]
    jitter = np.linspace(-0.15, 0.15, len(rows)) if len(rows) > 1 else np.zeros(1)
    ax.plot(cols + jitter, rows + jitter, "-o", color="orange", markersize=3, linewidth=1.5)
    ax.plot(cols[0], rows[0], "s", color="lime", markersize=9, label="start")
    ax.legend(loc="upper right", fontsize=7)
    return fig


def learning_curve_figure(episodes, probabilities, pmax: float | None, *, title: str = "",
                          values=None):
    """Exact probability of the greedy policy at checkpoints, with the Pmax line, and
    optionally the estimate U(x0) per episode."""
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.step(episodes, probabilities, where="post", label="exact P(greedy policy)")
    if values is not None:
        ax.plot(np.arange(1, len(values) + 1), values, color="0.5", linewidth=0.8,
                label="U(x0) (estimate)")
    if pmax is not None:
        ax.axhline(pmax, color="red", linestyle="--", label=f"Pmax = {pmax:.4g}")
    ax.set_xlabel("episode")
    ax.set_ylabel("probability")
    ax.set_ylim(-0.02, 1.05)
    ax.set_title(title)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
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
