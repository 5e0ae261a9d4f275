"""``ltlrl plot``: real figures from a learning result on a grid world."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np

from ltlrl.cli import main

ROOT = Path(__file__).resolve().parents[2]


def test_plot_writes_real_figures(tmp_path, capsys):
    run = tmp_path / "run"
    assert (
        main(
            [
                "learn",
                str(ROOT / "examples" / "case1.toml"),
                "--episodes",
                "200",
                "--check-every",
                "20",
                "--out",
                str(run),
                "--quiet",
            ]
        )
        == 0
    )
    assert main(["plot", str(run)]) == 0
    out = capsys.readouterr().out
    figures = run / "figures"
    for stem in ("values", "trajectory", "learning_curve"):
        png = figures / f"{stem}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        img = mpimg.imread(png)
        assert img.shape[0] > 200 and img.shape[1] > 200
        assert float(np.std(img[..., :3])) > 0.05  # not a blank canvas
        assert (figures / f"{stem}.svg").read_text().lstrip().startswith("<?xml")
        assert f"{stem}.png" in out
    assert (figures / "automaton.dot").read_text().startswith("digraph")


def test_plot_refuses_non_grid_models(tmp_path, capsys):
    run = tmp_path / "run"
    assert (
        main(
            [
                "learn",
                str(ROOT / "examples" / "example1.json"),
                "--episodes",
                "20",
                "--out",
                str(run),
                "--quiet",
            ]
        )
        == 0
    )
    capsys.readouterr()
    proc = subprocess.run(
        [sys.executable, "-m", "ltlrl", "plot", str(run)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={"PYTHONPATH": str(ROOT / "src")},
    )
    assert proc.returncode == 2 and "not a grid world" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_plot_needs_a_result(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "ltlrl", "plot", str(tmp_path)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={"PYTHONPATH": str(ROOT / "src")},
    )
    assert proc.returncode == 2 and "holds no ltlrl learn result" in proc.stderr


def test_start_cell_probabilities_match_a_product_built_from_each_cell():
    """The per-cell exact probability of a learned policy equals the probability computed
    on a product built with that cell as the initial state (an independent build)."""
    import dataclasses

    from ltlrl import learn
    from ltlrl.analysis import policy_probability_product
    from ltlrl.models import load_model
    from ltlrl.product import build_product
    from ltlrl.reports.run_figures import start_cell_probabilities

    model = load_model(ROOT / "examples" / "case1.toml")
    res = learn(model, seed=2, episodes=60, target=None)
    got = start_cell_probabilities(model, res.product, res.product_policy)
    aut = res.product.automaton
    for s in range(model.num_states):
        start = dataclasses.replace(model, initial=s)
        product = build_product(start, aut)
        policy = res.spec.product_policy(product, res.policy)
        expect = policy_probability_product(product, policy)
        if not np.isnan(got[s]):
            assert abs(got[s] - expect) < 1e-9, s
    assert np.isfinite(got).sum() >= model.num_states // 2
    assert abs(got[model.initial] - res.policy_probability) < 1e-9


def test_plot_bad_results_are_one_line_errors(tmp_path, capsys):
    import json
    import shutil

    run = tmp_path / "run"
    assert (
        main(
            [
                "learn",
                str(ROOT / "examples" / "case1.toml"),
                "--episodes",
                "20",
                "--out",
                str(run),
                "--quiet",
            ]
        )
        == 0
    )
    capsys.readouterr()
    # The model path is recorded as given and absolute: plotting works from elsewhere.
    summary = json.loads((run / "result.json").read_text())
    assert Path(summary["model_file"]).is_absolute()

    def plot(*extra):
        proc = subprocess.run(
            [sys.executable, "-m", "ltlrl", "plot", str(run), *extra],
            capture_output=True,
            text=True,
            cwd=tmp_path,
            env={"PYTHONPATH": str(ROOT / "src")},
        )
        assert "Traceback" not in proc.stderr
        return proc

    assert plot().returncode == 0
    bad = plot("--model", str(ROOT / "examples" / "case2.toml"))
    assert bad.returncode == 2 and "does not fit" in bad.stderr
    summary["model"] = summary["model_file"] = str(tmp_path / "gone.toml")
    (run / "result.json").write_text(json.dumps(summary))
    bad = plot()
    assert bad.returncode == 2 and "give it with --model" in bad.stderr
    shutil.copy(run / "result.json", tmp_path / "keep.json")
    (run / "q.npz").write_text("not an archive")
    bad = plot("--model", str(ROOT / "examples" / "case1.toml"))
    assert bad.returncode == 2 and "cannot read" in bad.stderr and "q.npz" in bad.stderr
    (run / "result.json").write_text("{")
    bad = plot()
    assert bad.returncode == 2 and "cannot read" in bad.stderr and "result.json" in bad.stderr


def test_a_damaged_q_table_is_named_without_numpy_advice(tmp_path):
    run = tmp_path / "run"
    assert (
        main(
            [
                "learn",
                "case1",
                "--episodes",
                "20",
                "--recipe",
                "paper",
                "--out",
                str(run),
                "--quiet",
            ]
        )
        == 0
    )
    (run / "q.npz").write_text("not an archive")
    proc = subprocess.run(
        [sys.executable, "-m", "ltlrl", "plot", str(run)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env={"PYTHONPATH": str(ROOT / "src")},
    )
    assert (
        proc.returncode == 2
        and "q.npz: it is damaged or not written by ltlrl learn" in proc.stderr
        and "pickle" not in proc.stderr
    )


def _refined(tmp_path, k: int) -> Path:
    text = (ROOT / "examples" / "case2.toml").read_text()
    path = tmp_path / f"case2x{k}.toml"
    path.write_text(text.replace('name = "case2"', f'name = "case2x{k}"\nrefine = {k}'))
    return path


def test_a_big_grid_is_one_image_with_block_arrows_and_no_cell_text(tmp_path):
    """A 300 x 300 panel used to be a patch per obstacle, an arrow object and two texts per
    cell, and a figure 3.3 inches per column wide (13,828 pixels at 40 x 40)."""
    import matplotlib.pyplot as plt

    from ltlrl.models import load_model
    from ltlrl.reports import plots

    model = load_model(_refined(tmp_path, 60))
    assert (model.grid.rows, model.grid.cols) == (300, 300)
    values = np.linspace(0, 1, model.num_states)
    actions = ["N", "E", "S", "W", "R"] * (model.num_states // 5)
    fig = plots.grid_figure(model, values, actions, title="big")
    ax = fig.axes[0]
    assert max(fig.get_size_inches()) <= plots.MAX_PANEL_INCHES + 1.5
    assert len(ax.texts) == 0 and len(ax.patches) == 0
    (quiver,) = ax.collections[:1]
    assert 0 < len(quiver.U) <= plots.MAX_ARROWS_PER_SIDE**2
    assert "majority action per 8 x 8 cells" in ax.get_title()
    plt.close(fig)


def test_cell_text_reads_on_its_cell():
    """White text on viridis' yellow was hard to read: the colour follows the cell's."""
    import matplotlib.pyplot as plt

    from ltlrl.models import load_model
    from ltlrl.reports import plots

    viridis = plt.get_cmap("viridis")
    assert plots.text_colours(viridis(1.0)) == "black"
    assert plots.text_colours(viridis(0.0)) == "white"
    model = load_model("case1")
    values = np.where(np.arange(model.num_states) % 2 == 0, 1.0, 0.0)
    fig = plots.grid_figure(model, values)
    ax = fig.axes[0]
    by_value = {t.get_text(): t.get_color() for t in ax.texts if t.get_text() in ("1.00", "0.00")}
    assert by_value == {"1.00": "black", "0.00": "white"}
    plt.close(fig)


def test_plot_marks_unlearned_cells_and_caps_the_image(tmp_path, capsys, monkeypatch):
    import matplotlib

    monkeypatch.setitem(matplotlib.rcParams, "svg.fonttype", "none")  # titles as text
    run = tmp_path / "run"
    assert (
        main(
            [
                "learn",
                str(_refined(tmp_path, 8)),
                "--recipe",
                "paper",
                "--episodes",
                "30",
                "--no-verify",
                "--out",
                str(run),
                "--quiet",
            ]
        )
        == 0
    )
    assert main(["plot", str(run)]) == 0
    figures = run / "figures"
    img = mpimg.imread(figures / "values.png")
    assert img.shape[1] <= 3600 and img.shape[0] <= 1300  # was 13,828 pixels wide
    svg = (figures / "values.svg").read_text()
    assert "grey: start cells the run never learned from" in svg
    assert main(["plot", str(run), "--no-exact"]) == 0
    svg = (figures / "values.svg").read_text()
    assert "exact Pmax per start cell" not in svg and "learned U per start cell" in svg
    capsys.readouterr()


def test_plot_leaves_the_exact_panels_out_by_default_only_on_big_grids(
    tmp_path, capsys, monkeypatch
):
    import matplotlib

    from ltlrl.reports import run_figures

    monkeypatch.setitem(matplotlib.rcParams, "svg.fonttype", "none")  # titles as text
    run = tmp_path / "run"
    assert (
        main(
            [
                "learn",
                str(_refined(tmp_path, 2)),
                "--recipe",
                "paper",
                "--episodes",
                "10",
                "--no-verify",
                "--out",
                str(run),
                "--quiet",
            ]
        )
        == 0
    )
    assert main(["plot", str(run)]) == 0  # 100 states: drawn
    assert "exact Pmax per start cell" in (run / "figures" / "values.svg").read_text()
    monkeypatch.setattr(run_figures, "EXACT_PANELS_UP_TO", 50)  # as if it were big
    assert main(["plot", str(run)]) == 0
    assert "exact Pmax per start cell" not in (run / "figures" / "values.svg").read_text()
    assert main(["plot", str(run), "--exact"]) == 0  # asked for: drawn anyway
    assert "exact Pmax per start cell" in (run / "figures" / "values.svg").read_text()
    capsys.readouterr()
