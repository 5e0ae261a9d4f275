"""The sweep engine and ``ltlrl sweep``: cells from a sweep file, the same records on one
process, two processes and Ray, resuming, failing cells, the table, bad sweep files."""

from __future__ import annotations

import csv
import dataclasses
import itertools
import json
import sys

import pytest

from ltlrl.cli import main
from ltlrl.errors import SweepError
from ltlrl.learning.settings import DEFAULT_RECIPE
from ltlrl.sweep import Cell, columns, load_sweep, model_digest, read_records, run_sweep

#: What depends on the machine and the moment, not on the cell.
TIMING = {"seconds", "compile_seconds", "wall_seconds", "host"}
TINY = {"episodes": 40}


def tiny_cells() -> list[Cell]:
    """Four quick cells: two bundled models, the paper recipe, two seeds."""
    return [
        Cell.make(m, None, "paper", seed, TINY) for m in ("example1", "case1") for seed in (0, 1)
    ]


def results(summary: dict) -> list[dict]:
    return [
        {k: v for k, v in r.items() if k not in TIMING and k != "traceback"}
        for r in summary["records"]
    ]


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> dict:
    """The tiny sweep run in this process."""
    return run_sweep(tiny_cells(), tmp_path_factory.mktemp("ref") / "out")


def test_a_sweep_file_expands_into_every_combination_once(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(
        'models = ["case1", "example1"]\nrecipes = ["paper", "robust"]\n'
        'seeds = [3, 5, 8]\nautomata = ["e-ldgba", "ldba"]\n'
        "[settings]\ncheck_every = 7\n[vary]\nepisodes = [10, 20]\n"
        'alpha = [0.1, "inverse"]\n'
    )
    sweep = load_sweep(path)
    assert len(sweep.cells) == 2 * 2 * 2 * 3 * 2 * 2
    combos = {
        (
            c.model,
            c.recipe,
            c.automaton,
            c.seed,
            dict(c.settings)["episodes"],
            dict(c.settings)["alpha"],
        )
        for c in sweep.cells
    }
    assert combos == set(
        itertools.product(
            ("case1", "example1"),
            ("paper", "robust"),
            ("e-ldgba", "ldba"),
            (3, 5, 8),
            (10, 20),
            (0.1, "inverse"),
        )
    )
    assert all(dict(c.settings)["check_every"] == 7 and c.task is None for c in sweep.cells)
    assert set(sweep.models) == {"case1", "example1"}
    # Tasks multiply too; a model file is found relative to the sweep file.
    (tmp_path / "m.json").write_text(_bundled_text("example1.json"))
    path.write_text('models = ["m.json"]\ntasks = ["G F r1", "F G r0", "G !r2"]\nseeds = 2\n')
    sweep = load_sweep(path)
    assert [(c.task, c.seed) for c in sweep.cells] == [
        (t, s) for t in ("G F r1", "F G r0", "G !r2") for s in (0, 1)
    ]
    assert {c.recipe for c in sweep.cells} == {DEFAULT_RECIPE} == {"bounded"}  # the default


def _bundled_text(name: str) -> str:
    from ltlrl.models import bundled

    return bundled.path(name).read_text()


def test_one_and_two_processes_give_the_same_records(reference, tmp_path):
    two = run_sweep(tiny_cells(), tmp_path / "two", jobs=2)
    assert results(two) == results(reference)
    assert two["cells"] == 4 and two["done"] == 4 and two["failed"] == 0
    # Every record is the cell's: a verified run with the same seed (the paper recipe
    # has no verified stop, so it learns the same) reports the same exact numbers.
    import ltlrl

    for r in reference["records"]:
        res = ltlrl.learn(ltlrl.load_model(r["model"]), None, "paper", seed=r["seed"], **TINY)
        assert (r["steps"], r["episodes"], r["stop_reason"]) == (
            res.steps,
            res.episodes,
            res.stop_reason,
        )
        assert r["pmax"] == pytest.approx(res.pmax, abs=1e-12)
        assert r["policy_probability"] == pytest.approx(res.policy_probability, abs=1e-12)
        assert r["estimated_probability"] == res.value


def test_an_interrupted_sweep_resumes_with_the_cells_not_done(reference, tmp_path):
    out = tmp_path / "out"

    def stop_after_two(rec, finished, total):
        if finished == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(tiny_cells(), out, progress=stop_after_two)
    assert len(read_records(out)) == 2
    with open(out / "results.csv") as fh:  # the table of the finished cells
        assert len(list(csv.DictReader(fh))) == 2
    again = run_sweep(tiny_cells(), out)
    assert (again["skipped"], again["ran"], again["done"]) == (2, 2, 4)
    assert results(again) == results(reference)
    done = run_sweep(tiny_cells(), out)  # nothing left to do
    assert (done["skipped"], done["ran"]) == (4, 0)


def test_a_failing_cell_is_recorded_and_the_others_run(tmp_path):
    cells = [*tiny_cells()[:2], Cell.make("example1", "G F nowhere", "paper", 0, TINY)]
    summary = run_sweep(cells, tmp_path / "out", jobs=2)
    assert (summary["done"], summary["failed"]) == (2, 1)
    bad = summary["records"][2]
    assert bad["status"] == "failed" and bad["policy_probability"] is None
    assert bad["error"].startswith("UnknownPropositionError: the task mentions 'nowhere'")
    assert [r["status"] for r in summary["records"][:2]] == ["ok", "ok"]
    again = run_sweep(cells, tmp_path / "out")
    assert again["ran"] == 0 and again["failed"] == 1  # failures are results too
    retried = run_sweep(cells, tmp_path / "out", retry_failed=True)
    assert retried["ran"] == 1 and retried["failed"] == 1


def test_the_table_has_one_row_per_cell_and_the_documented_columns(reference, tmp_path):
    cells = [dataclasses.replace(c, tags=(("group", "g1"),)) for c in tiny_cells()]
    summary = run_sweep(cells, tmp_path / "out")
    with open(tmp_path / "out" / "results.csv") as fh:
        reader = csv.DictReader(fh)
        rows = list(reader)
    assert reader.fieldnames == columns(summary["records"])
    assert reader.fieldnames[:9] == [
        "id",
        "model",
        "task",
        "recipe",
        "seed",
        "automaton",
        "settings",
        "setting_episodes",
        "group",
    ]
    assert {
        "pmax",
        "policy_probability",
        "steps",
        "seconds",
        "stop_reason",
        "error",
        "estimated_probability",
        "lower_bound",
        "upper_bound",
    } <= set(reader.fieldnames)
    assert len(rows) == 4 and {r["group"] for r in rows} == {"g1"}
    for row, rec in zip(rows, reference["records"]):
        assert float(row["policy_probability"]) == rec["policy_probability"]
        assert int(row["steps"]) == rec["steps"] and row["setting_episodes"] == "40"
    assert not (tmp_path / "out" / "summary.png").exists()  # the engine returns data only


def test_a_cell_id_covers_the_model_content():
    from ltlrl.models import load_model

    model = load_model("example1")
    other = dataclasses.replace(model, horizon=model.horizon + 1)
    cell = tiny_cells()[0]
    assert model_digest(model) == model_digest(load_model("example1"))
    assert cell.key(model_digest(model)) != cell.key(model_digest(other))
    assert cell.key(model_digest(model)) != dataclasses.replace(cell, seed=7).key(
        model_digest(model)
    )


def test_in_memory_models_by_name(reference, tmp_path):
    from ltlrl.models import load_model

    cells = [dataclasses.replace(c, model=f"mem/{c.model}") for c in tiny_cells()]
    summary = run_sweep(
        cells,
        tmp_path / "out",
        jobs=2,
        models={f"mem/{n}": load_model(n) for n in ("example1", "case1")},
    )
    strip = [{k: v for k, v in r.items() if k not in ("id", "model")} for r in results(summary)]
    assert strip == [
        {k: v for k, v in r.items() if k not in ("id", "model")} for r in results(reference)
    ]


def test_another_sweep_in_the_folder_is_refused_unless_forced(tmp_path):
    run_sweep(tiny_cells()[:1], tmp_path / "out")
    with pytest.raises(SweepError, match="holds another sweep .1 cells differ.; --force"):
        run_sweep(tiny_cells()[:2], tmp_path / "out")
    forced = run_sweep(tiny_cells()[1:2], tmp_path / "out", force=True)
    assert forced["ran"] == 1 and len(read_records(tmp_path / "out")) == 1


def test_without_ray_installed_the_error_says_how_to_get_it(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray fails
    with pytest.raises(SweepError, match=r"pip install 'ltlrl\[cluster\]'"):
        run_sweep(tiny_cells()[:1], tmp_path / "out", ray="local")


def test_ray_runs_the_same_records(reference, tmp_path):
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        summary = run_sweep(tiny_cells(), tmp_path / "out", ray="local")
        assert ray.is_initialized()  # a Ray the caller started is left running
    finally:
        ray.shutdown()
    assert results(summary) == results(reference)


# -- the command line ------------------------------------------------------------------------
def sweep_cli(capsys, *argv) -> tuple[int, str, str]:
    code = main(["sweep", *map(str, argv)])
    out, err = capsys.readouterr()
    return code, out, err


def test_the_verb_runs_a_sweep_file_and_summarises_it(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(
        'models = ["example1"]\nrecipes = ["paper"]\nseeds = 2\n[vary]\nepisodes = [20, 40]\n'
    )
    code, out, err = sweep_cli(capsys, path, "--out", tmp_path / "o", "--json", "--jobs", "2")
    summary = json.loads(out)
    assert code == 0 and (summary["cells"], summary["done"], summary["failed"]) == (4, 4, 0)
    assert "sweep: 4 cells, 0 already done, running 4 on 2 processes" in err
    assert err.count("example1 paper seed") == 4
    assert (tmp_path / "o" / "summary.png").read_bytes()[:4] == b"\x89PNG"  # the verb's figure
    code, out, err = sweep_cli(capsys, path, "--out", tmp_path / "o", "--json", "--quiet")
    assert code == 0 and json.loads(out)["skipped"] == 4 and err == ""
    path.write_text('models = ["example1"]\nrecipes = ["paper"]\nseeds = 3\n')
    code, out, err = sweep_cli(capsys, path, "--out", tmp_path / "o")
    assert code == 2 and "holds another sweep" in err and len(err.splitlines()) == 1


@pytest.mark.parametrize(
    "text, needle",
    [
        ('models = ["case1"]\nrecipe = ["paper"]\n', "unknown key(s) 'recipe'"),
        ('models = ["case1"]\nrecipes = ["papier"]\n', "no recipe 'papier'"),
        (
            'models = ["case1"]\nrecipes = ["paper"]\n[vary]\nepsilonn = [0.1]\n',
            "unknown learning setting(s) epsilonn for QLearning",
        ),
        (
            'models = ["case1"]\nrecipes = ["paper"]\n[settings]\nepisodes = -5\n',
            "setting 'episodes' must be int ≥ 0, not -5",
        ),
        ('models = ["nosuchmodel"]\n', "model 'nosuchmodel': no such model file"),
        ('models = ["case1"]\ntasks = ["G F ("]\n', "tasks[0] 'G F (': cannot parse"),
        ('models = ["case1"]\nseeds = 0\n', "'seeds' must be at least 1"),
        ('models = "case1\n', "not valid TOML"),
        ('recipes = ["paper"]\n', "'models' is missing"),
        ('models = ["case1"]\nautomata = ["dra"]\n', "no automaton 'dra'"),
    ],
)
def test_a_bad_sweep_file_is_one_line_before_any_run(tmp_path, capsys, text, needle):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code, out, err = sweep_cli(capsys, path, "--out", tmp_path / "o")
    assert code == 2 and out == "" and "Traceback" not in err
    assert len(err.splitlines()) == 1 and err.startswith(f"ltlrl: error: {path}: "), err
    assert needle in err, err
    assert not (tmp_path / "o").exists()  # nothing started


def test_a_missing_sweep_file_is_one_line(tmp_path, capsys):
    code, _, err = sweep_cli(capsys, tmp_path / "none.toml", "--out", tmp_path / "o")
    assert code == 2 and err == f"ltlrl: error: no such sweep file: {tmp_path / 'none.toml'}\n"


def test_the_docs_sweep_file_expands_as_it_says(tmp_path):
    import re
    from pathlib import Path

    page = (Path(__file__).resolve().parents[1] / "docs" / "sweeps.md").read_text()
    section = page.split("# Sweeps", 1)[1]
    block = re.search(r"```text\n(.*?)```", section, re.S).group(1)
    (tmp_path / "SWEEP.toml").write_text(block)
    sweep = load_sweep(tmp_path / "SWEEP.toml")
    assert len(sweep.cells) == 2 * 2 * 5 * 2  # models × recipes × seeds × episodes
    assert {dict(c.settings)["check_every"] for c in sweep.cells} == {100}


def test_the_parquet_table_equals_the_csv_one(tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    from ltlrl.sweep import write_table

    records = [
        {
            "id": "a",
            "model": "m",
            "seed": 0,
            "setting_epsilon": 0.1,
            "steps": 5,
            "policy_probability": 0.5,
            "status": "ok",
        },
        {
            "id": "b",
            "model": "m",
            "seed": 1,
            "setting_epsilon": "inverse",
            "steps": None,
            "policy_probability": None,
            "status": "failed",
        },
    ]
    write_table(tmp_path, records)
    table = pq.read_table(tmp_path / "results.parquet").to_pylist()
    with open(tmp_path / "results.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["setting_epsilon"] for r in table] == ["0.1", "inverse"]  # mixed: as text
    assert [r["steps"] for r in table] == [5, None]
    assert [r["id"] for r in rows] == [r["id"] for r in table]
    assert list(rows[0]) == list(table[0])


def test_the_sweep_never_imports_the_reports():
    """Data flows one way: the sweep returns records, the reports (and the verb) draw
    them; no module of ltlrl.sweep imports ltlrl.reports, even inside a function."""
    import ast
    from pathlib import Path

    import ltlrl.sweep

    for path in Path(ltlrl.sweep.__file__).parent.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = (
                [node.module or ""]
                if isinstance(node, ast.ImportFrom)
                else [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else []
            )
            assert not any(n.startswith("ltlrl.reports") for n in names), path.name
