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
    assert main(["learn", str(ROOT / "examples" / "case1.toml"), "--episodes", "200",
                 "--check-every", "20", "--out", str(run), "--quiet"]) == 0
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
    assert main(["learn", str(ROOT / "examples" / "example1.json"), "--episodes", "20",
                 "--out", str(run), "--quiet"]) == 0
    capsys.readouterr()
    proc = subprocess.run([sys.executable, "-m", "ltlrl", "plot", str(run)],
                          capture_output=True, text=True, cwd=ROOT,
                          env={"PYTHONPATH": str(ROOT / "src")})
    assert proc.returncode == 2 and "not a grid world" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_plot_needs_a_result(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "ltlrl", "plot", str(tmp_path)],
                          capture_output=True, text=True, cwd=ROOT,
                          env={"PYTHONPATH": str(ROOT / "src")})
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
    assert main(["learn", str(ROOT / "examples" / "case1.toml"), "--episodes", "20",
                 "--out", str(run), "--quiet"]) == 0
    capsys.readouterr()
    # The model path is recorded as given and absolute: plotting works from elsewhere.
    summary = json.loads((run / "result.json").read_text())
    assert Path(summary["model_file"]).is_absolute()

    def plot(*extra):
        proc = subprocess.run([sys.executable, "-m", "ltlrl", "plot", str(run), *extra],
                              capture_output=True, text=True, cwd=tmp_path,
                              env={"PYTHONPATH": str(ROOT / "src")})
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
