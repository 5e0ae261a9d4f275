"""The sweep engine: many learning runs (cells), each scored exactly, one tidy table.

A :class:`Cell` names one run: a model (by name), a task, a recipe, a seed, settings
overrides, the automaton (E-LDGBA or the degeneralised LDBA) and optional tags (extra
columns, e.g. a benchmark's family). :func:`run_cell` learns it model-free
(``verify=False``: nothing reads p_S or p_L during learning, the protocol of every
learning benchmark), then scores the returned greedy policy exactly (``pmax``,
``policy_probability``). :func:`run_sweep` runs cells in this process (``jobs=1``), in
``jobs`` worker processes, or as Ray tasks (``ray=ADDRESS``), and keeps one record per
finished cell in ``OUT/cells/<id>.json`` (written atomically), so an interrupted or
rerun sweep skips the cells already done; a cell that fails is recorded with its error
and the others go on. At the end: ``OUT/results.csv`` (and ``results.parquet`` when
pyarrow is importable); the summary figure of the records is the caller's
(:func:`ltlrl.reports.sweep_figure.summary_figure`, ``ltlrl sweep``'s ``OUT/summary.png``):
data flows from the sweep to the reports, never back.

Models are named by strings: a model file, a bundled example's name, or anything else
:func:`ltlrl.models.load_model` reads; in-memory models (generated ones) are passed to
:func:`run_sweep` as ``models={name: PLMDP}``. Every model is loaded once, in the
calling process, before any run starts (a bad one is an error there), and sent to the
workers once; a cell's id covers the model's *content*, so a changed model file makes
new cells instead of reusing stale records.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import signal
import socket
import time
import traceback
from collections import OrderedDict
from collections.abc import Callable, Generator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ltlrl import atomic
from ltlrl.errors import LtlrlError, SweepError
from ltlrl.models.plmdp import PLMDP

if TYPE_CHECKING:
    from ltlrl.learning.samples import Samples

#: A run succeeds when the exact probability of its policy is >= SUCCESS_RATIO · Pmax.
SUCCESS_RATIO = 0.99
#: The automata a cell may learn with: the E-LDGBA (the paper's) or its degeneralised
#: LDBA (one accepting set and a round counter; the baseline of the paper's Fig. 4).
AUTOMATA = ("e-ldgba", "ldba")
FORMAT = "ltlrl-sweep/1"

#: The table's columns, in order (settings columns ``setting_<name>`` and tag columns
#: follow these).
CELL_COLUMNS = ("id", "model", "task", "recipe", "seed", "automaton", "settings")
RESULT_COLUMNS = (
    "status",
    "error",
    "pmax",
    "policy_probability",
    "success",
    "estimated_probability",
    "value_error",
    "episodes",
    "steps",
    "stop_reason",
    "seconds",
    "compile_seconds",
    "wall_seconds",
    "learner",
    "acceptance_sets",
    "product_states",
    "model_states",
    "lower_bound",
    "upper_bound",
    "delta",
    "p_min",
    "samples",
    "true_p_min",
    "n_star",
    "policy_choices",
    "floor_ratio",
    "missed_support",
    "host",
)
RESERVED = frozenset(
    CELL_COLUMNS + RESULT_COLUMNS + ("model_digest", "curves", "traceback", "max_seconds")
)


@dataclass(frozen=True)
class Cell:
    """One learning run of a sweep.

    ``model``: a model's name (file, bundled example, or a key of ``run_sweep``'s
    ``models``). ``task``: LTL text, None for the model's own. ``settings``: overrides of
    the recipe's fields, as sorted ``(name, value)`` pairs (:meth:`make` sorts a dict).
    ``curves``: learning curves of :class:`~ltlrl.learning.LearningResult` to keep in the
    cell's JSON record (e.g. ``"curve_reward"``; never in the table). ``tags``: extra
    columns, ``(name, value)`` pairs. ``max_seconds``: a wall-time cap on the learning
    (checked between chunks; stop reason "callback", the policy at that point scored).
    """

    model: str
    task: str | None
    recipe: str
    seed: int
    settings: tuple[tuple[str, Any], ...] = ()
    automaton: str = "e-ldgba"
    curves: tuple[str, ...] = ()
    tags: tuple[tuple[str, Any], ...] = ()
    max_seconds: float | None = None

    @classmethod
    def make(
        cls,
        model: str,
        task: str | None,
        recipe: str,
        seed: int,
        settings: Mapping[str, Any] | None = None,
        *,
        tags: Mapping[str, Any] | None = None,
        **kw: Any,
    ) -> Cell:
        """A cell from plain dicts of settings and tags."""
        return cls(
            model,
            task,
            recipe,
            int(seed),
            tuple(sorted((settings or {}).items())),
            tags=tuple(sorted((tags or {}).items())),
            **kw,
        )

    def identity(self) -> dict[str, Any]:
        """Everything that determines the cell's result except the model's content."""
        return {
            "model": self.model,
            "task": self.task,
            "recipe": self.recipe,
            "seed": self.seed,
            "settings": [list(p) for p in self.settings],
            "automaton": self.automaton,
            "curves": list(self.curves),
            "tags": [list(p) for p in self.tags],
            "max_seconds": self.max_seconds,
        }

    def key(self, model_digest: str) -> str:
        """The cell's id: a hash of :meth:`identity` and the model's content digest."""
        text = json.dumps([self.identity(), model_digest], sort_keys=True, default=repr)
        return hashlib.sha1(text.encode()).hexdigest()[:16]

    def label(self) -> str:
        """A short human-readable name (progress lines)."""
        extra = "".join(f" {k}={v}" for k, v in self.settings)
        aut = "" if self.automaton == "e-ldgba" else f" ({self.automaton})"
        return f"{self.model} {self.recipe}{aut} seed {self.seed}{extra}"


def model_digest(model: PLMDP) -> str:
    """A hash of what learning and scoring read of a model (structure, probabilities,
    labels, task, horizon; not its name or map layout)."""
    h = hashlib.sha1()
    for part in (
        model.state_names,
        model.action_names,
        model.props,
        (model.initial, model.initial_label, model.task, model.horizon),
    ):
        h.update(repr(part).encode())
    for arr in (
        model.choice_ptr,
        model.choice_action,
        model.trans_ptr,
        model.trans_next,
        model.trans_prob,
        model.label_ptr,
        model.label_set,
        model.label_prob,
    ):
        a = np.ascontiguousarray(arr)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


# -- one cell -----------------------------------------------------------------------------
#: Products and their exact Pmax, per (model digest, task, automaton, frontier), kept by
#: each worker across its cells (the seeds of one task share them).
_PRODUCTS: OrderedDict[tuple, tuple[Any, float]] = OrderedDict()
_PRODUCTS_KEPT = 8


def _automaton(task: str, kind: str):
    from ltlrl.automata import translate

    aut = translate(task)
    if kind == "ldba":
        from ltlrl.automata.degeneralize import degeneralize

        aut = degeneralize(aut)
    return aut


def _scored_product(model: PLMDP, digest: str, task: str, kind: str, spec):
    """The EP-MDP the learner's policy lives on, and its exact Pmax (cached)."""
    from ltlrl.analysis import max_probability_product
    from ltlrl.product import build_product

    key = (digest, task, kind, bool(spec.frontier))
    if key in _PRODUCTS:
        _PRODUCTS.move_to_end(key)
        return _PRODUCTS[key]
    product = build_product(model, spec.automaton, frontier=spec.frontier)
    found = (product, float(max_probability_product(product).pmax))
    _PRODUCTS[key] = found
    while len(_PRODUCTS) > _PRODUCTS_KEPT:
        _PRODUCTS.popitem(last=False)
    return found


def missed_support(model: PLMDP, samples: Samples) -> int:
    """A model-based learner's known MDP choices (every required sample taken) whose
    observed successors miss a true successor: the trap its certificate's p_min
    assumption guards against."""
    missed = 0
    for c in np.nonzero(samples.known())[0].tolist():
        true = set(model.trans_next[model.trans_ptr[c] : model.trans_ptr[c + 1]].tolist())
        seen = set(samples.out_s[c, : samples.n_out[c]].tolist())
        missed += seen != true
    return missed


def _cell_columns(cell: Cell) -> dict[str, Any]:
    rec: dict[str, Any] = {
        "model": cell.model,
        "task": cell.task,
        "recipe": cell.recipe,
        "seed": cell.seed,
        "automaton": cell.automaton,
        "settings": json.dumps(dict(cell.settings), sort_keys=True),
    }
    rec.update({f"setting_{k}": v for k, v in cell.settings})
    rec.update(dict(cell.tags))
    return rec


def run_cell(cell: Cell, model: PLMDP | None = None, digest: str | None = None) -> dict:
    """Learn ``cell`` model-free, then score its policy exactly; the cell's record
    (:data:`CELL_COLUMNS`, :data:`RESULT_COLUMNS`, ``setting_*`` and tag columns, and
    ``curves``/``traceback`` for the JSON record). Any exception of the run is recorded
    (``status`` "failed", ``error``), never raised; Ctrl-C is raised.

    ``model``: the loaded model (default: ``load_model(cell.model)``); ``digest``: its
    :func:`model_digest` (computed if not given)."""
    t0 = time.perf_counter()
    rec: dict[str, Any] = {**_cell_columns(cell), **dict.fromkeys(RESULT_COLUMNS)}
    rec.update(status="failed", success=False, host=f"{socket.gethostname()}:{os.getpid()}")
    try:
        from ltlrl.pipeline import learn

        if model is None:
            from ltlrl.models import load_model

            model = load_model(cell.model)
        digest = digest or model_digest(model)
        task = cell.task if cell.task is not None else model.task
        if task is None:
            raise SweepError(f"model {cell.model!r} records no task; give one in 'tasks'")
        rec["task"] = task
        aut = _automaton(task, cell.automaton)
        cap = cell.max_seconds
        result = learn(
            model,
            aut,
            cell.recipe,
            seed=cell.seed,
            verify=False,
            callback=None if cap is None else (lambda p: p.seconds > cap),
            **dict(cell.settings),
        )
        if result.stop_reason == "interrupted":  # learn() caught Ctrl-C: not a result
            raise KeyboardInterrupt
        product, pmax = _scored_product(model, digest, task, cell.automaton, result.spec)
        from ltlrl.verify import policy_probability_of_rows

        p = policy_probability_of_rows(result.spec, product, result.policy)
        compile_s = float(result.compile_seconds or 0.0)
        rec.update(
            status="ok",
            pmax=pmax,
            policy_probability=p,
            success=bool(p >= SUCCESS_RATIO * pmax - 1e-9),
            estimated_probability=float(result.value),
            value_error=abs(float(result.value) - p),
            episodes=int(result.episodes),
            steps=int(result.steps),
            stop_reason=result.stop_reason,
            seconds=float(result.seconds) - compile_s,
            compile_seconds=compile_s,
            learner=result.learner,
            acceptance_sets=int(result.spec.acceptance_sets),
            product_states=int(product.num_states),
            model_states=model.num_states,
            true_p_min=float(min(model.trans_prob.min(), model.label_prob.min())),
        )
        if result.certificate is not None:  # the learner's own, from its samples
            rec.update(
                {
                    k: result.certificate.get(k)
                    for k in ("lower_bound", "upper_bound", "delta", "p_min", "samples", "n_star")
                }
            )
            # The floor its certificate implies: n* draws of every choice the policy takes.
            from ltlrl.analysis import policy_mdp_choices

            reached = policy_mdp_choices(
                product, result.spec.product_policy(product, result.policy)
            )
            rec["policy_choices"] = int(len(reached))
            if rec["n_star"]:
                rec["floor_ratio"] = rec["steps"] / max(1, rec["n_star"] * len(reached))
            from ltlrl.learning.model_based import learned_samples
            from ltlrl.learning.settings import ModelBased

            if isinstance(result.settings, ModelBased):  # its tables (the bounded has none)
                samples = learned_samples(result.state, result.spec, result.settings)
                rec["missed_support"] = missed_support(model, samples)
        if cell.curves:
            rec["curves"] = {
                name: np.asarray(getattr(result, name)).tolist() for name in cell.curves
            }
    except Exception as exc:  # the cell failed: recorded, the sweep goes on
        rec["error"] = f"{type(exc).__name__}: {exc}"
        rec["traceback"] = traceback.format_exc(limit=-8)
    rec["wall_seconds"] = time.perf_counter() - t0
    return rec


# -- executors ------------------------------------------------------------------------------
_WORKER_MODELS: dict[str, tuple[PLMDP, str]] = {}


def _init_worker(models: dict[str, tuple[PLMDP, str]]) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
    _WORKER_MODELS.clear()
    _WORKER_MODELS.update(models)


def _run_in_worker(cell: Cell) -> dict:
    model, digest = _WORKER_MODELS[cell.model]
    return run_cell(cell, model, digest)


#: The work of an executor: (cell id, cell) pairs; it yields (cell id, record) pairs.
Work = Sequence[tuple[str, Cell]]


def _local(todo: Work, models, jobs: int) -> Generator[tuple[str, dict], None, None]:
    if jobs <= 1:
        for cid, cell in todo:
            model, digest = models[cell.model]
            yield cid, run_cell(cell, model, digest)
        return
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    pool = ProcessPoolExecutor(jobs, initializer=_init_worker, initargs=(dict(models),))
    futures = {pool.submit(_run_in_worker, cell): cid for cid, cell in todo}
    pending = set(futures)
    try:
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in finished:
                yield futures[fut], fut.result()
    except BaseException:  # Ctrl-C (or the caller stopped): the running cells are lost
        workers = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in workers:
            proc.terminate()
        raise
    pool.shutdown()


RAY_HINT = "pip install 'ltlrl[cluster]'"


def _ray_module():
    try:
        import ray
    except ModuleNotFoundError as exc:
        if exc.name != "ray":
            raise
        raise SweepError(f"running a sweep on Ray needs ray ({RAY_HINT})") from None
    return ray


def _ray(todo: Work, models, address: str, jobs: int) -> Generator[tuple[str, dict], None, None]:
    """Cells as Ray tasks (one CPU each). ``address``: "local" starts a private local
    instance (``jobs`` CPUs when jobs > 1); anything else is ``ray.init``'s address
    ("auto", "ray://host:10001", ...). A Ray already initialised in this process is used
    as it is (and left running)."""
    ray = _ray_module()
    started = False
    if not ray.is_initialized():
        kwargs: dict[str, Any] = {
            "include_dashboard": False,
            "log_to_driver": False,
            "configure_logging": False,
        }
        try:
            if address == "local":
                ray.init(num_cpus=jobs if jobs > 1 else None, **kwargs)
            else:
                ray.init(address=address, **kwargs)
        except Exception as exc:  # no cluster there, a bad address, ...
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
            raise SweepError(
                f"cannot start Ray at {address!r}: {type(exc).__name__}"
                + (f": {first}" if first else "")
            ) from None
        started = True
    try:
        refs = {name: ray.put(m) for name, m in models.items()}  # each model sent once
        remote = ray.remote(num_cpus=1, max_retries=0)(_run_remote)
        pending = {remote.remote(cell, refs[cell.model]): (cid, cell) for cid, cell in todo}
        try:
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1)
                for ref in ready:
                    cid, cell = pending.pop(ref)
                    try:
                        rec = ray.get(ref)
                    except Exception as exc:  # the worker died (out of memory, a node lost)
                        rec = {
                            **_cell_columns(cell),
                            **dict.fromkeys(RESULT_COLUMNS),
                            "status": "failed",
                            "success": False,
                            "error": f"ray: {type(exc).__name__}: "
                            f"{str(exc).strip().splitlines()[0][:300]}",
                        }
                    yield cid, rec
        except BaseException:
            for ref in pending:
                ray.cancel(ref, force=True)
            raise
    finally:
        if started:
            ray.shutdown()


def _run_remote(cell: Cell, model: tuple[PLMDP, str]) -> dict:
    return run_cell(cell, *model)


# -- the output folder ------------------------------------------------------------------------
def _cells_dir(out: Path) -> Path:
    return out / "cells"


def read_records(out: str | os.PathLike[str]) -> dict[str, dict]:
    """The cell records kept in a sweep folder, by id (unreadable files are skipped:
    an atomic write never leaves one, but a hand-edited folder may)."""
    folder = _cells_dir(Path(out))
    records = {}
    for path in sorted(folder.glob("*.json")) if folder.is_dir() else ():
        try:
            rec = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        records[path.stem] = rec
    return records


def _prepare_out(out: Path, ids: list[str], spec: Any, force: bool) -> None:
    """Make ``out`` ready: a new sweep folder, or the same sweep's (resume); another
    sweep's only with ``force`` (its records are then dropped)."""
    meta = out / "sweep.json"
    if meta.exists():
        try:
            old = json.loads(meta.read_text())
            old_ids = set(old["cells"])
        except (OSError, ValueError, KeyError, TypeError):
            old_ids = None
        if old_ids != set(ids):
            if not force:
                what = (
                    "an unreadable sweep.json"
                    if old_ids is None
                    else f"another sweep ({len(old_ids ^ set(ids))} cells differ)"
                )
                raise SweepError(
                    f"{out} holds {what}; --force starts this sweep afresh "
                    "there, or choose another --out"
                )
            import shutil

            shutil.rmtree(_cells_dir(out), ignore_errors=True)
    elif out.exists() and not out.is_dir():
        raise SweepError(f"--out {out} is a file, not a folder")
    elif out.is_dir() and any(out.iterdir()) and not force:
        raise SweepError(f"{out} is not empty and holds no sweep; --force uses it anyway")
    try:
        atomic.check_writable(_cells_dir(out))
    except OSError as exc:
        raise SweepError(f"cannot write to {out}: {exc.strerror or exc}") from None
    atomic.write_json(meta, {"format": FORMAT, "spec": spec, "cells": ids})


def columns(records: Sequence[dict]) -> list[str]:
    """The table's columns for these records: the fixed ones, then ``setting_*`` and
    tag columns in first-seen order."""
    fixed = [*CELL_COLUMNS, *RESULT_COLUMNS]
    extra: dict[str, None] = {}
    for r in records:
        for k in r:
            if k not in RESERVED and k != "model_digest":
                extra[k] = None
    settings = sorted(k for k in extra if k.startswith("setting_"))
    tags = [k for k in extra if not k.startswith("setting_")]
    return [*fixed[: len(CELL_COLUMNS)], *settings, *tags, *fixed[len(CELL_COLUMNS) :]]


def write_table(out: Path, records: Sequence[dict]) -> list[Path]:
    """``results.csv`` (and ``results.parquet`` if pyarrow is importable), one row per
    cell in the sweep's order."""
    cols = columns(records)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in records:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in cols})
    written = [atomic.write_text(out / "results.csv", buf.getvalue())]
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return written
    rows = [{k: r.get(k) for k in cols} for r in records]
    for k in cols:  # a column of mixed kinds (a setting 0.1 here, "inverse" there): text
        kinds = {float if type(r[k]) is int else type(r[k]) for r in rows if r[k] is not None}
        if len(kinds) > 1:
            for r in rows:
                r[k] = None if r[k] is None else str(r[k])
    table = pa.Table.from_pylist(rows)
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    data = sink.getvalue().to_pybytes()
    written.append(atomic.atomic_write(out / "results.parquet", lambda fh: fh.write(data)))
    return written


def describe(rec: dict) -> str:
    """One line on a cell's record: what ran, and its result or error."""
    extra = "".join(f" {k[8:]}={v}" for k, v in rec.items() if k.startswith("setting_"))
    aut = "" if rec.get("automaton") in (None, "e-ldgba") else f" ({rec['automaton']})"
    what = f"{rec.get('model')} {rec.get('recipe')}{aut} seed {rec.get('seed')}{extra}"
    if rec.get("status") != "ok":
        return f"{what}: FAILED: {rec.get('error')}"
    return (
        f"{what}: P {rec['policy_probability']:.4g} of Pmax {rec['pmax']:.4g}, "
        f"{rec['steps']:,} steps, {rec['seconds']:.2f} s"
    )


# -- the sweep ------------------------------------------------------------------------------
Progress = Callable[[dict, int, int], object]


def _resolve_models(
    cells: Sequence[Cell], models: Mapping[str, PLMDP] | None
) -> dict[str, tuple[PLMDP, str]]:
    """Every model the cells name, loaded once, with its digest (LtlrlError for a bad
    one, naming it)."""
    from ltlrl.models import load_model

    given = dict(models or {})
    out: dict[str, tuple[PLMDP, str]] = {}
    for name in dict.fromkeys(c.model for c in cells):
        model = given.get(name)
        if model is None:
            model = load_model(name)
        out[name] = (model, model_digest(model))
    return out


def check_cells(cells: Sequence[Cell]) -> None:
    """SweepError for what would make every run of a cell fail the same way: an unknown
    recipe or setting, a setting out of range, an unknown automaton or curve, a tag
    named like a column, a duplicate cell."""
    from ltlrl.learning.result import LearningResult
    from ltlrl.learning.settings import resolve

    seen: set[str] = set()
    for c in cells:
        try:
            resolve(c.recipe, **dict(c.settings))
        except LtlrlError as exc:
            raise SweepError(f"{c.label()}: {exc}") from None
        if c.automaton not in AUTOMATA:
            raise SweepError(
                f"{c.label()}: no automaton {c.automaton!r} (have: {', '.join(AUTOMATA)})"
            )
        for name in c.curves:
            if not name.startswith("curve_") or not hasattr(LearningResult, name):
                raise SweepError(f"{c.label()}: no learning curve {name!r}")
        for k, _ in c.tags:
            if k in RESERVED or k.startswith("setting_"):
                raise SweepError(f"tag {k!r} is the name of a column")
        ident = json.dumps(c.identity(), sort_keys=True, default=repr)
        if ident in seen:
            raise SweepError(f"the cell {c.label()} occurs twice")
        seen.add(ident)


def run_sweep(
    cells: Sequence[Cell],
    out: str | os.PathLike[str],
    *,
    jobs: int = 1,
    ray: str | None = None,
    models: Mapping[str, PLMDP] | None = None,
    spec: Any = None,
    force: bool = False,
    retry_failed: bool = False,
    progress: Progress | None = None,
    log: Callable[[str], object] | None = None,
) -> dict:
    """Run ``cells`` into the folder ``out``; return the summary (``cells``, ``done``,
    ``failed``, ``skipped``, ``ran``, ``seconds``, ``out``, ``records``: every cell's
    record in the order of ``cells``).

    Cells already recorded in ``out`` are skipped (failed ones rerun with
    ``retry_failed``). ``out`` may hold only the same sweep (the same cells) unless
    ``force``. ``jobs``: worker processes (1: this process); ``ray``: run on Ray instead
    (see :func:`_ray`). ``models``: in-memory models by the names cells use. ``spec``: a
    JSON-ready description stored in ``out/sweep.json``. ``progress(record, finished,
    total)`` is called after each cell run; ``log`` receives one line when the runs
    start and one per finished cell (:func:`describe`). On Ctrl-C the finished cells stay recorded
    and the table of those is written before KeyboardInterrupt propagates."""
    t0 = time.perf_counter()
    if jobs < 1:
        raise SweepError(f"jobs must be at least 1, not {jobs}")
    out = Path(out)
    cells = list(cells)
    check_cells(cells)
    loaded = _resolve_models(cells, models)
    ids = [c.key(loaded[c.model][1]) for c in cells]
    _prepare_out(out, ids, spec, force)
    if ray is not None:
        _ray_module()  # fail now (one line), not after the first cells
    kept = read_records(out)
    todo = [
        (i, c)
        for i, c in zip(ids, cells)
        if i not in kept or (retry_failed and kept[i].get("status") != "ok")
    ]
    skipped = len(cells) - len(todo)
    if log is not None:
        where = (
            f"on Ray ({ray})"
            if ray is not None
            else "in this process"
            if jobs == 1
            else f"on {jobs} processes"
        )
        log(
            f"sweep: {len(cells)} cells, {skipped} already done, running {len(todo)} "
            f"{where}; records in {_cells_dir(out)}"
        )
    runs = _ray(todo, loaded, ray, jobs) if ray is not None else _local(todo, loaded, jobs)
    ran = 0
    model_of = dict(zip(ids, (c.model for c in cells)))

    def finish() -> list[dict]:
        recs = [kept[i] for i in ids if i in kept]
        write_table(out, recs)
        return recs

    try:
        for cid, rec in runs:
            rec = {"id": cid, **rec, "model_digest": loaded[model_of[cid]][1]}
            atomic.write_json(_cells_dir(out) / f"{cid}.json", rec)
            kept[cid] = rec
            ran += 1
            if progress is not None:
                progress(rec, ran, len(todo))
            if log is not None:
                log(f"[{time.perf_counter() - t0:8.1f} s] {ran}/{len(todo)} {describe(rec)}")
    except KeyboardInterrupt:
        finish()
        raise
    finally:
        runs.close()  # stops the executor's workers if the loop was left early
    records = finish()
    failed = sum(r.get("status") != "ok" for r in records)
    return {
        "cells": len(cells),
        "done": len(records) - failed,
        "failed": failed,
        "skipped": skipped,
        "ran": ran,
        "seconds": round(time.perf_counter() - t0, 3),
        "out": str(out),
        "records": records,
    }


__all__ = [
    "AUTOMATA",
    "CELL_COLUMNS",
    "RESULT_COLUMNS",
    "SUCCESS_RATIO",
    "Cell",
    "check_cells",
    "columns",
    "describe",
    "missed_support",
    "model_digest",
    "read_records",
    "run_cell",
    "run_sweep",
    "write_table",
]
