"""``ltlrl plot`` of a model-based (default-learner) run: its learning curve is the
estimate and the certified bounds per plan round against samples (issue 17, item 5)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import matplotlib
import numpy as np

from ltlrl.cli import main

ROOT = Path(__file__).resolve().parents[2]


def test_a_default_learner_run_records_its_plans_and_plots_them(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(matplotlib.rcParams, "svg.fonttype", "none")  # legend as text
    run = tmp_path / "run"
    assert (
        main(["learn", "case3", "--recipe", "model-based-tight", "--out", str(run), "--quiet"]) == 0
    )
    summary = json.loads((run / "result.json").read_text())
    assert summary["learner"] == "model-based" and not (run / "checkpoints.csv").exists()
    with open(run / "plans.csv", newline="") as fh:
        plans = list(csv.DictReader(fh))
    assert len(plans) >= 2
    steps = [int(r["steps"]) for r in plans]
    assert steps == sorted(steps) and steps[-1] == summary["steps"]
    for r in plans:  # a certificate: a lower bound below the upper bound, both in [0, 1]
        assert 0.0 <= float(r["lower_bound"]) <= float(r["upper_bound"]) <= 1.0
    last = plans[-1]  # the final plan is the returned policy: its certificate is the run's
    assert float(last["estimate"]) == summary["estimated_probability"]
    assert float(last["lower_bound"]) == summary["lower_bound"]
    assert float(last["upper_bound"]) == summary["upper_bound"]
    capsys.readouterr()
    assert main(["plot", str(run), "--quiet"]) == 0
    assert "learning_curve.png" in capsys.readouterr().out
    svg = (run / "figures" / "learning_curve.svg").read_text()
    for text in ("certified lower bound", "certified upper bound", "estimate", "samples"):
        assert text in svg, text


def test_the_plan_curve_draws_the_recorded_numbers():
    import matplotlib.pyplot as plt

    from ltlrl.reports.plots import plan_curve_figure

    fig = plan_curve_figure(
        [100, 400, 900], [0.5, 0.9, 1.0], [0.0, 0.6, 0.95], [1.0, 1.0, 0.99], 1.0
    )
    ax = fig.axes[0]
    by_label = {ln.get_label(): ln for ln in ax.get_lines()}
    lower = by_label["certified lower bound on P(plan)"]
    upper = by_label["certified upper bound on Pmax"]
    assert np.array_equal(lower.get_xdata(), [100, 400, 900])
    assert np.array_equal(lower.get_ydata(), [0.0, 0.6, 0.95])
    assert np.array_equal(upper.get_ydata(), [1.0, 1.0, 0.99])
    assert ax.get_xlabel().startswith("samples")
    plt.close(fig)
