"""Figures that read (issue 17, item 16): titles that do not overlap, arrows for
Gymnasium's actions, a strip map's panels stacked, a 500 x 500 grid's axes, labels and
path, trajectories on cell centres over coloured labels, legends in the singular, a
sweep's recipes side by side, and the report naming the recipes right."""

from __future__ import annotations

import re
from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.collections import PathCollection
from matplotlib.quiver import Quiver

from ltlrl.cli import main
from ltlrl.models import load_model
from ltlrl.reports import plots, run_figures

ROOT = Path(__file__).resolve().parents[2]


def _plot_capturing(monkeypatch, run: Path) -> dict:
    """``plot_run`` on ``run``, with every figure kept (drawn) before it is saved."""
    figures = {}
    save = plots.save

    def keep(fig, stem):
        fig.canvas.draw()
        figures[Path(stem).name] = fig
        written = save(fig, stem)
        return written

    monkeypatch.setattr(plots, "save", keep)
    monkeypatch.setattr(plt, "close", lambda *a: None)
    run_figures.plot_run(run)
    return figures


def _learn(run: Path, model: str) -> None:
    assert main(["learn", model, "--out", str(run), "--quiet", "--json"]) == 0


def _overlap(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


@pytest.mark.parametrize("model", ["case1", "case2"])  # case 1's 4 columns overlapped
def test_the_three_panels_titles_do_not_overlap(model, tmp_path, monkeypatch, capsys):
    run = tmp_path / "run"
    _learn(run, model)
    fig = _plot_capturing(monkeypatch, run)["values"]
    renderer = fig.canvas.get_renderer()
    boxes = [ax.title.get_window_extent(renderer) for ax in fig.axes if ax.get_title()]
    assert len(boxes) == 3
    for i in range(3):
        for j in range(i + 1, 3):
            assert not _overlap(boxes[i], boxes[j]), (i, j, boxes[i], boxes[j])
    for ax in fig.axes:  # and no title runs past its own panel's column much
        if ax.get_title():
            t = ax.title.get_window_extent(renderer)
            a = ax.get_window_extent(renderer)
            assert t.width <= 1.25 * a.width


def test_gymnasium_actions_get_arrows():
    model = load_model("gym:FrozenLake-v1")
    names = ["LEFT", "DOWN", "RIGHT", "UP"]
    actions = [names[s % 4] for s in range(model.num_states)]
    fig = plots.grid_figure(model, np.ones(model.num_states), actions, title="greedy policy")
    (quiver,) = [c for c in fig.axes[0].collections if isinstance(c, Quiver)]
    assert len(quiver.U) == model.num_states  # one arrow per cell
    expect = {"LEFT": (-1, 0), "DOWN": (0, 1), "RIGHT": (1, 0), "UP": (0, -1)}
    for a, u, v in zip(actions, quiver.U, quiver.V):
        assert (np.sign(u), np.sign(v)) == expect[a], a  # rows grow downwards
    plt.close(fig)


def test_a_strip_map_stacks_its_panels_with_readable_text(tmp_path, monkeypatch, capsys):
    """CliffWalking's 4 x 12 panels were a 2965 x 391 px strip."""
    run = tmp_path / "run"
    _learn(run, "gym:CliffWalking-v1")
    fig = _plot_capturing(monkeypatch, run)["values"]
    w, h = fig.get_size_inches()
    assert 0.4 <= w / h <= 2.5, (w, h)  # was 7.6
    panels = [ax for ax in fig.axes if ax.get_title()]
    assert len(panels) == 3
    cols = {round(ax.get_position().x0, 3) for ax in panels}
    assert len(cols) == 1  # one under the other
    # Text size against the figure's width (what a reader sees when it fits a screen).
    sizes = [t.get_fontsize() for ax in panels for t in ax.texts]
    assert sizes and min(sizes) / w >= 7 / 12
    # and the Gymnasium actions are arrows here too
    assert any(isinstance(c, Quiver) and len(c.U) for ax in panels for c in ax.collections)


@pytest.fixture(scope="module")
def big(tmp_path_factory):
    text = (ROOT / "examples" / "case2.toml").read_text()
    path = tmp_path_factory.mktemp("big") / "case2x100.toml"
    path.write_text(text.replace('name = "case2"', 'name = "case2x100"\nrefine = 100'))
    model = load_model(path)
    assert (model.grid.rows, model.grid.cols) == (500, 500)
    return model


def test_a_500_grid_fits_its_axes_and_marks_goals_and_hazards(big):
    values = np.linspace(0, 1, big.num_states)
    actions = ["N", "E", "S", "W"] * (big.num_states // 4)
    fig = plots.grid_figure(big, values, actions, title="big", task=big.task)
    ax = fig.axes[0]
    assert ax.get_xlim() == (-0.5, 499.5) and ax.get_ylim() == (499.5, -0.5)
    legend = ax.get_legend()
    assert legend is not None
    names = {t.get_text() for t in legend.get_texts()}
    assert names == {"Base1", "Base2", "Base3", "Obs"}
    colours = {h.get_color() for h in legend.legend_handles}
    assert len(colours) == 4
    plt.close(fig)


def test_a_500_grid_trajectory_is_visible(big):
    g = big.grid
    at = {(int(r), int(c)): s for s, (r, c) in enumerate(zip(g.cell_row, g.cell_col))}
    r, c = int(g.cell_row[big.initial]), int(g.cell_col[big.initial])
    path = [big.initial]
    for k in range(25):
        r, c = (r - 1, c) if k % 3 else (r, c + 1)
        path.append(at[(r, c)])
    fig = plots.trajectory_figure(big, path, title="25 steps", task=big.task)
    ax = fig.axes[0]
    (x0, x1), (y1, y0) = ax.get_xlim(), ax.get_ylim()
    assert x1 - x0 <= 40 and y1 - y0 <= 40  # the path's neighbourhood, not 500 cells
    assert x0 >= -0.5 and x1 <= 499.5 and y0 >= -0.5 and y1 <= 499.5
    rows, cols = g.cell_row[path], g.cell_col[path]
    assert x0 <= cols.min() and cols.max() <= x1 and y0 <= rows.min() and rows.max() <= y1
    (quiver,) = [q for q in ax.collections if isinstance(q, Quiver)]
    assert len(quiver.U) == 25
    plt.close(fig)


def test_the_trajectory_is_on_cell_centres_over_coloured_labels():
    model = load_model("case2")
    g = model.grid
    at = {(int(r), int(c)): s for s, (r, c) in enumerate(zip(g.cell_row, g.cell_col))}
    cells = [(4, 0), (4, 1), (3, 1), (3, 1), (2, 1), (2, 2), (2, 1)]  # a stay, a way back
    fig = plots.trajectory_figure(model, [at[x] for x in cells], title="t", task=model.task)
    ax = fig.axes[0]
    (quiver,) = [q for q in ax.collections if isinstance(q, Quiver)]
    offsets = quiver.get_offsets()
    assert np.array_equal(offsets, np.round(offsets))  # on centres: no jitter
    moves = [(a, b) for a, b in zip(cells, cells[1:]) if a != b]
    assert [tuple(o[::-1]) for o in offsets] == [a for a, _ in moves]
    assert [(v, u) for u, v in zip(quiver.U, quiver.V)] == [
        (b[0] - a[0], b[1] - a[1]) for a, b in moves
    ]
    stays = [c for c in ax.collections if isinstance(c, PathCollection)]
    assert stays and tuple(stays[0].get_offsets()[0][::-1]) == (3, 1)
    start = [ln for ln in ax.get_lines() if ln.get_marker() == "o"]
    assert start and (start[0].get_xdata()[0], start[0].get_ydata()[0]) == (0, 4)
    # Obs cells shaded by their probability: (1, 3) has Obs 0.9, (4, 3) Obs 0.1.
    alpha = {}
    for im in ax.get_images():
        arr = im.get_array()
        if arr.ndim == 3 and arr.shape[2] == 4:
            rgb = tuple(np.round(arr[1, 3, :3], 3))
            if arr[1, 3, 3] > 0 and arr[4, 3, 3] > 0:
                alpha[rgb] = (arr[1, 3, 3], arr[4, 3, 3])
    ((high, low),) = alpha.values()
    assert high > low > 0
    # No label text in the cells' corners any more.
    corners = [t for t in ax.texts if abs(t.get_position()[0] % 1 - 0.55) < 1e-9]
    assert not corners
    labels = {t.get_text() for t in ax.get_legend().get_texts()}
    assert "Obs (avoid): p 0.1–0.9" in labels and "start" in labels
    plt.close(fig)


def test_avoided_props_are_those_the_task_keeps_false_forever():
    assert plots.avoided_props("G !Obs & G F Base1") == {"Obs"}
    assert plots.avoided_props("F goal & G !hole") == {"hole"}
    assert plots.avoided_props("G (Sply -> X (!Sply U Base1)) & G !Obs") == {"Obs"}  # a trigger
    assert plots.avoided_props("F !a & G F b") == set()


def test_the_reward_density_legend_is_singular_for_one_set(tmp_path, monkeypatch):
    from ltlrl.reports.reproduce import reproduce_reward_density

    monkeypatch.setitem(matplotlib.rcParams, "svg.fonttype", "none")
    saved = {}
    save = plots.save

    def keep(fig, stem):
        saved[Path(stem).name] = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
        return save(fig, stem)

    monkeypatch.setattr(plots, "save", keep)
    reproduce_reward_density(tmp_path, episodes=5, runs=1)
    (labels,) = saved.values()
    assert "LDBA (1 accepting set)" in labels and "E-LDGBA (3 accepting sets)" in labels


def test_the_sweep_summary_shows_every_recipes_points(tmp_path, monkeypatch):
    from ltlrl.reports import sweep_figure

    kept = []
    monkeypatch.setattr(plt, "close", lambda fig=None: kept.append(fig))
    records = [
        {"recipe": r, "status": "ok", "pmax": 1.0, "policy_probability": 1.0, "steps": 10}
        for r in ("model-based", "robust", "paper")
    ]
    sweep_figure.summary_figure(records, tmp_path / "summary.png")
    ax = kept[0].axes[0]
    points = [c for c in ax.collections if isinstance(c, PathCollection)]
    assert len(points) == 3
    xs = [float(c.get_offsets()[0][0]) for c in points]
    assert len(set(xs)) == 3  # the same (Pmax, P) is not drawn three times on one spot
    assert all(abs(x - 1.0) <= sweep_figure.DODGE for x in xs)
    shapes = {tuple(map(tuple, c.get_paths()[0].vertices.round(3))) for c in points}
    assert len(shapes) == 3  # a marker each
    assert all(len(c.get_facecolor()) == 0 or c.get_facecolor()[0][3] == 0 for c in points)


def test_the_report_does_not_call_robust_the_default():
    from ltlrl.reports.reproduce import scalability_report

    text = scalability_report([], 0, 100)["markdown"]
    assert "Default (robust)" not in text and "robust Q-learning recipe" in text
    committed = (ROOT / "docs" / "reproduce" / "report.md").read_text()
    assert not re.search(r"[Dd]efault \(robust\)|default recipe \(seed", committed)


def test_a_bounded_runs_map_has_its_plans_arrows(tmp_path, monkeypatch, capsys):
    """The bounded learner's run directory holds the point estimate's values where its
    plan goes (its tables were all zeros: no arrows, an empty learned map)."""
    run = tmp_path / "run"
    assert main(["learn", "case1", "--recipe", "bounded", "--out", str(run), "--quiet"]) == 0
    fig = _plot_capturing(monkeypatch, run)["values"]
    panels = [ax for ax in fig.axes if ax.get_title()]
    arrows = [c for ax in panels for c in ax.collections if isinstance(c, Quiver)]
    assert arrows and sum(len(c.U) for c in arrows) >= 5
