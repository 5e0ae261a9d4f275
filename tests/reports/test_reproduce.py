"""``ltlrl reproduce example1`` and ``case1`` with small budgets: real figures, right numbers."""

from __future__ import annotations

import matplotlib.image as mpimg
import numpy as np
import pytest

from ltlrl.cli import main
from ltlrl.reports.reproduce import CASE1_PUBLISHED, reproduce_case1, reproduce_example1


def _real_png(path):
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    img = mpimg.imread(path)
    assert img.shape[0] > 150 and float(np.std(img[..., :3])) > 0.05


def test_example1_numbers_and_figure(tmp_path):
    res = reproduce_example1(tmp_path, episodes=100)
    assert res["pmax"] == 1.0 and res["plain_memoryless"] == 0.0 and res["ep_memoryless"] == 1.0
    assert res["learned"] == 1.0
    _real_png(tmp_path / "example1_learning_curve.png")
    assert "| best memoryless policy, plain product (no frontier) | 0 | 0 |" in res["markdown"]


def test_case1_exact_table_equals_the_paper(tmp_path):
    res = reproduce_case1(tmp_path, episodes=200)
    assert res["agrees_with_published"]
    assert np.allclose(res["exact"], CASE1_PUBLISHED, atol=1e-9)
    learned = np.array(res["learned"])
    assert ((learned >= -1e-12) & (learned <= np.array(CASE1_PUBLISHED) + 1e-9)).all()
    for stem in ("case1_values", "case1_learning_curve"):
        _real_png(tmp_path / f"{stem}.png")
        assert (tmp_path / f"{stem}.svg").is_file()
    assert "0.9 / 0.9 /" in res["markdown"]


def test_cli_reproduce_writes_report(tmp_path, capsys):
    assert main(["reproduce", "example1", "--out", str(tmp_path), "--episodes", "50"]) == 0
    report = (tmp_path / "report.md").read_text()
    assert "Example 1" in report and "example1_learning_curve.png" in report
    assert "report.md" in capsys.readouterr().out


def test_label_cases_smoke(tmp_path):
    from ltlrl.reports.reproduce import reproduce_label_case

    for name in ("case2", "case3"):
        res = reproduce_label_case(name, tmp_path, episodes=20)
        assert res["pmax"] == 1.0 and 0.0 <= res["learned"] <= 1.0
        assert 1 <= len(res["path"]) <= 26
        _real_png(tmp_path / f"{name}_trajectory.png")
        _real_png(tmp_path / f"{name}_learning_curve.png")
        assert "exact Pmax from the start | 1 | 1 |" in res["markdown"]


def test_reward_density_and_scalability_smoke(tmp_path):
    from ltlrl.reports.reproduce import reproduce_reward_density, reproduce_scalability

    res = reproduce_reward_density(tmp_path, episodes=30, runs=3)
    assert set(res["mean"]) == {"E-LDGBA", "LDBA"} and len(res["mean"]["LDBA"]) == 30
    assert all(v >= 0 for v in res["mean"]["E-LDGBA"])
    _real_png(tmp_path / "reward_density.png")
    res = reproduce_scalability(tmp_path, episodes=5, sides=(15,))
    row = res["rows"][0]
    assert row["mdp_states"] == 225 and row["pmax"] == 1.0 and row["tau"] == 300
    assert "| 15 × 15 | 225 (225) |" in res["markdown"]
    assert 0.0 <= row["p_violated"] <= 1.0 and 0.0 <= row["p_loop"] <= 1.0
    assert row["discounted_optimum_probability"] == 1.0
    # The model-based row: learned without verification, scored exactly, certified.
    mb = row["model_based"]
    assert mb["probability"] >= 0.99 * row["pmax"]
    assert mb["lower_bound"] == 1.0 == mb["upper_bound"] and mb["stop_reason"] == "converged"
    assert "certified P >=" in res["markdown"]


def test_office_policy_avoids_s6(tmp_path):
    """Fig. 5's claim, checked exactly: the learned policy never enters S6, and no policy
    can satisfy the task with positive probability while using S6 forever."""
    from ltlrl.reports.reproduce import reproduce_office

    res = reproduce_office(tmp_path, episodes=2000)
    assert res["pmax"] == 1.0 and res["learned"] >= 0.99
    assert res["p_enter_s6"] == 0.0
    assert res["pmax_via_s6"] == 0.0 and res["pmax_without_s6"] == 1.0
    _real_png(tmp_path / "office_policy.png")
    assert (tmp_path / "office_policy.svg").is_file()
    assert (
        "| probability that the learned policy ever enters S6 | 0 (avoids S6) | 0 |"
        in res["markdown"]
    )


def test_reproduce_adds_learning_curves_and_run_times(tmp_path):
    from ltlrl.reports.reproduce import reproduce

    report = reproduce(["example1", "office"], tmp_path, episodes=100).read_text()
    _real_png(tmp_path / "learning_curves.png")
    assert "## Learning curves" in report and "learning_curves.png" in report
    assert "| example1 |" in report and "| office |" in report and "| total |" in report


class _Terminal:
    """A stderr stand-in that says it is a terminal and keeps what is written."""

    def __init__(self):
        self.text = ""

    def isatty(self):
        return True

    def write(self, s):
        self.text += s

    def flush(self):
        pass


def test_jobs_run_the_independent_parts_side_by_side_with_the_same_report(tmp_path):
    """--jobs used to parallelise the reward-density runs only; now every case (and every
    row of the scalability table) is a part of its own, and the report is unchanged."""
    from ltlrl.progress import Status
    from ltlrl.reports.reproduce import reproduce

    cases = ["example1", "office", "reward-density"]
    one = reproduce(cases, tmp_path / "one", episodes=60).read_text()
    term = _Terminal()
    two = reproduce(
        cases, tmp_path / "two", episodes=60, jobs=2, status=Status(stream=term)
    ).read_text()

    def results(report):
        return report.split("## Run time")[0]

    assert results(one) == results(two)
    assert "| wall clock, 2 processes |" in two and "wall clock" not in one
    assert "reproduce: 3 parts on 2 processes" in term.text
    assert "reproduce: 3 of 3 parts done" in term.text


def test_scalability_rows_are_parts_of_their_own(tmp_path, monkeypatch):
    import ltlrl.reports.reproduce as rep

    monkeypatch.setattr(rep, "SCALABILITY_SIDES", (15, 25))
    term = _Terminal()
    from ltlrl.progress import Status

    report = rep.reproduce(
        ["scalability"], tmp_path, episodes=5, status=Status(stream=term)
    ).read_text()
    assert "| 15 × 15 | 225 (225) |" in report and "| 25 × 25 | 625 (625) |" in report
    assert "reproduce: scalability 15 x 15 (1 of 2)" in term.text
    assert "reproduce: scalability 25 x 25 (2 of 2)" in term.text


def test_reward_density_on_ray_equals_local(tmp_path):
    """The same study on a local Ray instance gives the same curves as on this process."""
    ray = pytest.importorskip("ray")
    from ltlrl.reports.reproduce import reproduce_reward_density

    local = reproduce_reward_density(tmp_path / "local", episodes=20, runs=2)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        remote = reproduce_reward_density(tmp_path / "ray", episodes=20, runs=2, ray="local")
    finally:
        ray.shutdown()
    assert remote["mean"] == local["mean"]
