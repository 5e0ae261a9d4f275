"""The ``ltlrl`` command line.

Every verb takes ``--json`` for a machine-readable summary on stdout. Bad input (any
:class:`~ltlrl.errors.LtlrlError`) and system errors (``OSError``: a full disk, a file
that cannot be written) exit with status 2 and one line on stderr naming the problem; a
closed pipe exits quietly with 141, like other Unix tools. Anything else is a bug in
ltlrl: its traceback is shown, with how to report it.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from ltlrl import __version__
from ltlrl.errors import LtlrlError
from ltlrl.interrupt import INTERRUPTED, exit_status, redelivered
from ltlrl.logic.formula import Formula
from ltlrl.logic.parser import LTLSyntaxError, parse


class UsageError(LtlrlError):
    """Bad input from the user: reported on one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def parse_args(self, args=None, namespace=None):  # an unknown flag points to its verb
        ns, extras = self.parse_known_args(args, namespace)
        if extras:
            verb = f"ltlrl {ns.verb}" if getattr(ns, "verb", None) else "ltlrl"
            self.exit(
                2,
                f"ltlrl: error: unrecognized arguments: {' '.join(extras)} (see '{verb} --help')\n",
            )
        return ns

    def error(self, message: str):  # one line, status 2, as for every other bad input
        self.exit(
            2,
            f"ltlrl: error: {message} (see 'ltlrl {self.prog.split()[-1]} --help')\n"
            if " " in self.prog
            else f"ltlrl: error: {message} (see 'ltlrl --help')\n",
        )


def seed_arg(text: str) -> int:
    """A ``--seed``: a non-negative integer."""
    try:
        seed = int(text)
    except ValueError:
        seed = -1
    if seed < 0:
        raise argparse.ArgumentTypeError(f"a seed is a non-negative integer, not {text!r}")
    return seed


def read_formula(text: str) -> Formula:
    """A formula given on the command line, or the path of a ``.ltl`` file holding one."""
    source = text
    if text.endswith(".ltl"):
        path = Path(text)
        if not path.is_file():
            raise UsageError(f"no such formula file: {text}")
        lines = [ln.split("#", 1)[0].strip() for ln in path.read_text().splitlines()]
        source = " ".join(ln for ln in lines if ln)
    try:
        return parse(source)
    except LTLSyntaxError as exc:
        where = f" in {text}" if source is not text else ""
        raise UsageError(f"cannot parse formula{where}: {exc}") from None


def _cmd_translate(args: argparse.Namespace) -> int:
    from ltlrl.automata.translation import translate

    formula = read_formula(args.formula)
    t0 = time.perf_counter()
    aut = translate(formula, selector=not args.no_selector)
    seconds = time.perf_counter() - t0
    fmt = "json" if args.json else args.format
    if fmt == "json":
        out = {
            "formula": str(formula),
            "aps": list(aut.aps),
            **aut.stats(),
            "seconds": round(seconds, 6),
        }
        sys.stdout.write(json.dumps(out) + "\n")
    else:
        from ltlrl.automata.output import to_str

        sys.stdout.write(to_str(aut, fmt))
    return 0


def _load_model(path: str, constants: str | None):
    from ltlrl.models import MissingConstantsError, load_model

    try:
        return load_model(path, constants=constants)
    except MissingConstantsError as exc:  # the command line's syntax, not Python's
        raise UsageError(
            f"{exc.where}: {exc.what()}: give {exc.pronoun()} a value with --const {exc.example()}"
        ) from None


def _model_file(arg: str) -> str:
    """The absolute path of the model file ``arg`` names (a bundled example's file for
    its name; a ``gym:`` id as it is)."""
    if arg.startswith("gym:"):
        return arg
    if not Path(arg).is_file():
        from ltlrl.models import bundled

        found = bundled.model_path(arg)
        if found is not None:
            return str(found.resolve())
    return str(Path(arg).resolve())


def _cmd_examples(args: argparse.Namespace) -> int:
    from ltlrl.models import bundled, load_model

    rows: list[dict[str, Any]] = []
    for name in bundled.names():
        path = bundled.model_path(name)
        assert path is not None  # names() lists the examples with a model file
        model = load_model(path)
        rows.append(
            {
                "name": name,
                "file": str(path),
                "states": int(model.num_states),
                "task": model.task,
                "horizon": model.horizon,
            }
        )
    if args.json:
        sys.stdout.write(json.dumps(rows) + "\n")
        return 0
    width = max((len(r["name"]) for r in rows), default=4)
    for r in rows:
        sys.stdout.write(f"{r['name']:<{width}}  {r['states']:>3} states  task {r['task']}\n")
    for name in bundled.other_files():  # by file: it needs constants (and stormpy)
        path = bundled.path(name)
        example = bundled.usage(name)
        sys.stdout.write(
            f"{name}: a PRISM model, used by its file ({path}) with --const; needs pip "
            "install 'ltlrl[prism]'" + (f"; e.g. {example}" if example else "") + "\n"
        )
    sys.stdout.write(
        f"(use a name wherever a model file goes, e.g. 'ltlrl learn "
        f"{rows[0]['name'] if rows else 'case1'}'; the files are in "
        f"{Path(rows[0]['file']).parent if rows else 'the package'})\n"
    )
    return 0


def _task_of(model, ltl: str | None, path: str) -> Formula:
    """The task: --ltl, else the one recorded in the model file; its propositions must
    be ones the model labels."""
    if ltl is None:
        if not model.task:
            raise UsageError(f"{path} records no task; give one with --ltl")
        ltl = model.task
    formula = read_formula(ltl)
    unknown = [a for a in formula.atoms() if a not in model.props]
    if unknown:
        known = ", ".join(model.props) or "none"
        raise UsageError(
            f"the task mentions {', '.join(map(repr, unknown))}, which "
            f"{path} does not declare (its propositions: {known})"
        )
    return formula


def _grid_text(model, values) -> str:
    g = model.grid
    cells = [
        ["#" if (r, c) in set(g.obstacles) else "." for c in range(g.cols)] for r in range(g.rows)
    ]
    for s, v in enumerate(values):
        cells[int(g.cell_row[s])][int(g.cell_col[s])] = f"{v:.4g}"
    width = max(len(x) for row in cells for x in row)
    lines = ["row\\col " + " ".join(f"{c:>{width}}" for c in range(g.cols))]
    for r, row in enumerate(cells):
        lines.append(f"{r:>7} " + " ".join(f"{x:>{width}}" for x in row))
    return "\n".join(lines) + "\n(row 0 at the top)\n"


def _cmd_check(args: argparse.Namespace) -> int:
    from ltlrl.progress import Status

    with Status(enabled=not args.quiet) as status:
        return _check(args, status)


def _check(args: argparse.Namespace, status) -> int:
    from ltlrl.analysis import max_probability_each_state, max_probability_product
    from ltlrl.analysis.reachability import PRECISION
    from ltlrl.automata import task_automaton
    from ltlrl.memory import release
    from ltlrl.product import build_product

    if args.precision is None:
        args.precision = PRECISION
    if not 0.0 < args.precision < 1.0:
        raise UsageError(f"need 0 < --precision < 1, not {args.precision}")
    t0 = time.perf_counter()
    status.phase(f"loading {args.model}")
    model = _load_model(args.model, args.const)
    release()  # the loader's temporaries (the explorer's hash table, ...)
    run = None
    if args.policy is not None:
        from ltlrl.learning.run_dir import read_run

        run = read_run(args.policy)
        if args.ltl is None:  # the run's own task
            args.ltl = run.task
    task = _task_of(model, args.ltl, args.model)
    policy_p = None
    status.phase("translating the task")
    if run is not None:
        from ltlrl.verify import ExactVerifier

        spec = run.spec_for(model, task)
        aut, frontier = spec.automaton, spec.frontier
    else:  # Pmax alone: the product without the frontier decides it (smaller by up to 2^K)
        aut, frontier = task_automaton(task), False
    status.phase(
        f"building the product ({model.num_states:,} states x {aut.num_states} automaton states)"
    )
    product = build_product(model, aut, frontier=frontier)
    release()  # the product builder's key map and buffers
    status.phase(
        f"exact Pmax on {product.num_states:,} product states (end components, interval iteration)"
    )
    if run is not None:
        verifier = ExactVerifier(model, spec, product=product, precision=args.precision)
        result = verifier.result
        status.phase("exact probability of the saved policy")
        policy_p = verifier(run.policy)
    else:
        result = max_probability_product(product, precision=args.precision, strategy=False)
    each = None
    if args.each_state:
        status.phase("Pmax from every state")
        each = max_probability_each_state(
            model, task, frontier=False, precision=args.precision, exact=False
        )
    status.clear()
    seconds = time.perf_counter() - t0
    prod = result.product
    out = {
        "model": args.model,
        "task": str(task),
        "pmax": float(result.pmax),
        "pmax_lower": float(result.pmax_lower),
        "pmax_upper": float(result.pmax_upper),
        "product_states": int(prod.num_states),
        "product_choices": int(prod.num_choices),
        "product_transitions": int(prod.num_transitions),
        "product_frontier": bool(prod.frontier),
        "automaton_states": int(prod.automaton.num_states),
        "acceptance_sets": int(prod.automaton.acceptance_sets),
        "mdp_states": int(model.num_states),
        "seconds": round(seconds, 6),
    }
    if each is not None:
        out["each_state"] = {name: float(v) for name, v in zip(model.state_names, each)}
    if run is not None:
        out["policy"] = str(args.policy)
        out["policy_probability"] = None if policy_p is None else float(policy_p)
    if args.json:
        sys.stdout.write(json.dumps(out) + "\n")
        return 0
    sys.stdout.write(
        f"model: {args.model} ({model.num_states} states)\n"
        f"task: {task}\n"
        f"Pmax from the initial state: {result.pmax:.10g} "
        f"(sound bounds [{result.pmax_lower:.10g}, {result.pmax_upper:.10g}])\n"
        + (
            f"probability of the policy in {args.policy}: {policy_p:.10g}\n"
            if run is not None
            else ""
        )
        + f"automaton: {out['automaton_states']} states, {out['acceptance_sets']} acceptance sets\n"
        f"product: {out['product_states']} states, {out['product_choices']} choices\n"
        f"time: {seconds:.3f} s\n"
    )
    if each is not None:
        sys.stdout.write("Pmax from each state:\n")
        if model.grid is not None:
            sys.stdout.write(_grid_text(model, each))
        else:
            for name, v in zip(model.state_names, each):
                sys.stdout.write(f"  {name}: {v:.10g}\n")
    return 0


def _cmd_certify(args: argparse.Namespace) -> int:
    from ltlrl.certificate import certify_policy, default_per_choice
    from ltlrl.learning.run_dir import read_run
    from ltlrl.learning.settings import ModelBased, check_field
    from ltlrl.learning.simulator import Simulator

    model = _load_model(args.model, args.const)
    run = read_run(args.policy)  # a RunDirError is reported like any bad input
    task = _task_of(model, args.ltl or run.task, args.model)
    spec = run.spec_for(model, task)
    check_field(ModelBased, "p_min", args.p_min, given_as="--p-min")  # the learner's rule
    check_field(ModelBased, "delta", args.delta, given_as="--delta")
    if args.samples is not None and args.samples < 1:
        raise UsageError(f"--samples must be at least 1, not {args.samples}")
    per_choice = args.samples or default_per_choice(spec, args.p_min, args.delta)
    tau = run.tau or model.horizon or 1000  # the run's own τ first
    cert = certify_policy(
        Simulator(model, spec.labels),
        spec,
        run.policy,
        p_min=args.p_min,
        delta=args.delta,
        per_choice=per_choice,
        seed=args.seed,
        tau=tau,
    )
    out = {
        "model": args.model,
        "policy": str(args.policy),
        "task": str(task),
        "samples_per_choice": per_choice,
        **cert.summary(),
    }
    if args.json:
        sys.stdout.write(json.dumps(out) + "\n")
        return 0
    sys.stdout.write(
        f"policy: {args.policy}\ntask: {task}\n"
        f"with confidence {1 - cert.delta:.4g}, if every non-zero probability is >= "
        f"{cert.p_min:g}:\n"
        f"  P(the policy satisfies the task) >= {cert.lower_bound:.6g}\n"
        f"  Pmax <= {cert.upper_bound:.6g}\n"
        f"samples: {cert.samples:,} simulator steps ({per_choice} per choice needed, "
        f"{cert.certified_choices} choices certified"
        + (
            f", {cert.unknown_policy_states} product states of the policy not"
            if cert.unknown_policy_states
            else ""
        )
        + ")\n"
        f"time: {cert.seconds:.2f} s\n"
    )
    return 0


def _learners() -> dict:
    """Learner name -> its settings class, from the one registry
    (:data:`ltlrl.learning.LEARNERS`)."""
    from ltlrl.learning import LEARNERS

    return {make.name: cls for cls, make in LEARNERS.items()}


def _cmd_learn(args: argparse.Namespace) -> int:
    from ltlrl.learning.run_dir import new_folders
    from ltlrl.progress import Status

    # Folders --out creates are removed again unless a run is written into them.
    with new_folders(args.out), Status(enabled=not args.quiet, mode=args.progress) as status:
        return _learn(args, status)


def _learn(args: argparse.Namespace, status) -> int:
    from ltlrl.learning.recipe_choice import settings_from_flags
    from ltlrl.learning.settings import DEFAULT_SEED
    from ltlrl.pipeline import learn

    status.phase(f"loading {args.model}")
    model = dataclasses.replace(_load_model(args.model, args.const), name=args.model)
    status.clear()
    task = _task_of(model, args.ltl, args.model)
    kept = None
    if args.resume:  # the run's record: refuses another --recipe, --ldba or --seed
        from ltlrl.learning.run_dir import check_resume

        recorded = check_resume(args.resume, recipe=args.recipe, ldba=args.ldba, seed=args.seed)
        kept = recorded.get("recipe")
    recipe_name, recipe, budget = settings_from_flags(args, _learners(), kept)
    seed = DEFAULT_SEED if args.seed is None else args.seed
    resume = None
    out = Path(args.out) if args.out else None
    if args.resume:
        resume = Path(args.resume) / "checkpoint.npz"
        out = out or Path(args.resume)
    if out is not None:  # fail now, not after the learning
        _check_out(
            out,
            force=args.force,
            resuming=args.resume is not None and _same_dir(out, Path(args.resume)),
        )
    target_task: Any = task  # the formula, or with --ldba its one-set automaton
    if args.ldba:  # the paper's Fig. 4 baseline: one accepting set (round counter)
        from ltlrl.automata.degeneralize import degeneralize
        from ltlrl.automata.translation import translate

        target_task = degeneralize(translate(task))
    with _source(args, model, recipe) as source:
        status.phase(
            f"preparing the learner on {model.num_states:,} states"
            + ("" if args.no_verify else ", the exact Pmax for checking")
            + " and the compiled kernels"
        )
        try:  # --episodes given: this call's budget; else a resume finishes its own
            result = learn(
                source,
                target_task,
                recipe,
                seed=seed,
                callback=status.progress,
                resume=resume,
                verify=not args.no_verify,
                **budget,
            )
        finally:
            status.clear()
    summary = _learn_summary(args, task, result, recipe_name, seed, source.kind == "env")
    if resume is not None and result.resumed_stopped:  # nothing recorded changes
        _say_nothing_to_do(args, result, summary)
        return 0
    status = 0
    if out is not None:
        out, status = _write_run_somewhere(out, result, model, summary)
    if args.json:
        sys.stdout.write(json.dumps(summary) + "\n")
    else:
        _print_learned(task, result, summary, out, resumed=resume is not None)
    if result.stop_reason == "interrupted":
        where = f"; resume with --resume {out}" if out is not None else ""
        sys.stderr.write(f"ltlrl: interrupted{where}\n")
        return INTERRUPTED
    return status


@contextmanager
def _source(args: argparse.Namespace, model, recipe) -> Iterator[Any]:
    """The source of ``ltlrl learn MODEL``'s samples: the model's tables; for a ``gym:``
    id (unless --simulator table) the toy-text environment's own step, its time limit
    the learner's longest episode, the converted PL-MDP ``model`` scoring the policy
    (unless --no-verify). The environment is closed afterwards."""
    from ltlrl.learning.settings import Sampling, overrides_from
    from ltlrl.learning.source import ModelSource, episode_length

    choice = Sampling(**overrides_from(args, Sampling)).simulator
    table = ModelSource(model)
    if choice == "table" or not args.model.startswith("gym:"):
        if choice == "env":
            raise UsageError(
                f"--simulator env needs a gym: environment id, not {args.model} "
                "(a model file is sampled from its tables)"
            )
        yield table
        return
    from ltlrl.envs import EnvSource, toytext_env

    longest = recipe.longest_episode(episode_length(recipe, table))
    env = toytext_env(args.model, max_episode_steps=longest)
    try:
        yield EnvSource(env, model=model, name=args.model, horizon=model.horizon)
    finally:
        env.close()


def _learn_summary(args, task, result, recipe_name: str, seed: int, on_env: bool) -> dict:
    """``result.json`` of ``ltlrl learn`` (and its ``--json`` line)."""
    from ltlrl.learning.run_dir import fingerprint_of

    def number(v, kind=float):
        return None if v is None else kind(v)

    summary = {
        "model": args.model,
        "model_file": _model_file(args.model),
        "task": str(task),
        "estimated_probability": float(result.estimated_probability),
        "policy_probability": number(result.policy_probability),
        "best_probability": number(result.best_probability),
        "best_episode": number(result.best_episode, int),
        "pmax": number(result.pmax),
        "episodes": int(result.episodes),
        "steps": int(result.steps),
        "steps_per_second": float(result.total_steps_per_second),  # every run of it
        "seconds": round(result.total_seconds, 6),
        "stop_reason": result.stop_reason,
        "seed": result.state.settings.get("seed", seed),  # a resume keeps the run's
        "recipe": recipe_name,
        "learner": result.learner,
        "ldba": bool(args.ldba),
        "frontier": bool(result.spec.frontier),
        "verified": not args.no_verify,
        "acceptance_sets": int(result.spec.acceptance_sets),
        "fingerprint": fingerprint_of(result),
    }
    if on_env:
        summary.update(
            {
                "simulator": "env",
                "labels": [int(x) for x in result.spec.labels],
                "discovered_states": result.simulator.discovered,
            }
        )
    if result.certificate is not None:  # the learner's own, from its own samples
        cert = result.certificate
        summary.update(
            {k: cert[k] for k in ("lower_bound", "upper_bound", "delta", "p_min", "samples")}
        )
        summary["certificate_seconds"] = cert["seconds"]
        # The bounded learner's: what stopped it, samples contradicting p_min.
        summary.update({k: cert[k] for k in ("stop", "contradictions") if k in cert})
    return summary


def _print_learned(task, result, summary: dict, out: Path | None, *, resumed: bool) -> None:
    """What ``ltlrl learn`` says without --json."""
    from ltlrl.progress import format_rate

    def fmt(v):
        return "-" if v is None else f"{v:.6g}"

    sys.stdout.write(
        f"task: {task}\nstopped: {result.stop_reason} after {result.episodes} episodes, "
        f"{result.steps:,} steps ({format_rate(result.total_steps_per_second)}, "
        f"{result.total_seconds:.2f} s" + (" in all its runs" if resumed else "") + ")\n"
        f"learned value U(x0): {fmt(summary['estimated_probability'])}   (the learner's "
        "own estimate: tends to the probability only as learning converges)\n"
        f"exact probability of the greedy policy: {fmt(summary['policy_probability'])}"
        f"   (Pmax {fmt(summary['pmax'])})\n"
        + (
            f"certificate from the samples alone: P(policy) >= "
            f"{summary['lower_bound']:.6g}, Pmax <= {summary['upper_bound']:.6g}, "
            f"with confidence {1 - summary['delta']:.3g} if every non-zero probability "
            f"is >= {summary['p_min']:.3g}\n"
            if result.certificate is not None
            else ""
        )
        + (
            f"wrote {out}/result.json, policy.csv, q.npz, curves.csv, checkpoint.npz\n"
            if out is not None
            else ""
        )
    )


def _say_nothing_to_do(args: argparse.Namespace, result, summary: dict) -> None:
    """A resumed run that had already stopped: one line (with --json, its summary),
    nothing written."""
    line = (
        f"nothing to do: the run in {args.resume} already stopped ({result.stop_reason} "
        f"after {result.episodes:,} episodes, {result.steps:,} steps); its record is unchanged"
        + ("; --episodes N runs N more" if result.stop_reason == "budget" else "")
    )
    if args.json:  # the record's seconds, without this call's
        seconds = round(result.total_seconds - result.seconds, 6)
        sys.stdout.write(json.dumps({**summary, "seconds": seconds, "nothing_to_do": line}) + "\n")
    else:
        sys.stdout.write(line + "\n")


def _same_dir(a: Path, b: Path) -> bool:
    return a.resolve() == b.resolve()


def _check_out(out: Path, *, force: bool, resuming: bool) -> None:
    """Refuse to replace a run unless --force (or it is the run being resumed), and make
    sure ``out`` can be written before any learning starts."""
    from ltlrl.atomic import check_writable, unwritable

    if (
        not force
        and not resuming
        and any((out / name).exists() for name in ("result.json", "checkpoint.npz"))
    ):
        raise UsageError(
            f"{out} already holds a run; --force replaces it, --resume {out} continues it"
        )
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out} is a file, not a folder")
    try:
        check_writable(out)
    except OSError as exc:
        raise UsageError(f"cannot write to {out}: {unwritable(out, exc)}") from None


def _write_run_somewhere(out: Path, result, model, summary) -> tuple[Path, int]:
    """Write the run into ``out``; if that fails after all (a full disk, a folder that
    became read-only), into a fresh temporary folder, and say where on one line.
    Returns the folder written and the exit status (2 when it is the fallback)."""
    import tempfile

    from ltlrl.learning.run_dir import write_run

    try:
        write_run(out, result, model, summary)
        return out, 0
    except OSError as exc:
        fallback = Path(tempfile.mkdtemp(prefix="ltlrl-run-"))
        write_run(fallback, result, model, summary)
        sys.stderr.write(
            f"ltlrl: error: cannot write the run to {out} "
            f"({exc.strerror or exc}); saved it in {fallback} instead\n"
        )
        return fallback, 2


def _cmd_plot(args: argparse.Namespace) -> int:
    from ltlrl.reports.run_figures import plot_run

    run = Path(args.run)
    if not (run / "result.json").is_file() or not (run / "q.npz").is_file():
        raise UsageError(f"{args.run} holds no ltlrl learn result (result.json, q.npz)")
    from ltlrl.progress import Status

    with Status(enabled=not args.quiet) as status:
        written = plot_run(
            run,
            model_path=args.model,
            steps=args.steps,
            seed=args.seed,
            exact=args.exact,
            status=status,
        )
    for path in written:
        sys.stdout.write(f"wrote {path}\n")
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from ltlrl.reports.reproduce import CASES, reproduce

    cases = CASES if args.case == "all" else (args.case,)
    if args.jobs < 1:
        raise UsageError("--jobs must be at least 1")
    if args.episodes is not None and args.episodes < 1:
        raise UsageError("--episodes must be at least 1")
    from ltlrl.atomic import check_writable, unwritable

    try:  # before any work, not after a minute of it
        check_writable(args.out)
    except OSError as exc:
        raise UsageError(f"cannot write to {args.out}: {unwritable(args.out, exc)}") from None
    from ltlrl.learning.run_dir import new_folders
    from ltlrl.progress import Status

    with new_folders(args.out), Status(enabled=not args.quiet) as status:
        report = reproduce(
            cases,
            args.out,
            seed=args.seed,
            episodes=args.episodes,
            jobs=args.jobs,
            ray=args.ray,
            status=status,
        )
    sys.stdout.write(f"wrote {report} and its figures\n")
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from ltlrl.sweep import load_sweep, run_sweep

    if args.jobs < 1:
        raise UsageError("--jobs must be at least 1")
    sweep = load_sweep(args.sweep)

    def log(line: str) -> None:
        sys.stderr.write(f"ltlrl: {line}\n")
        sys.stderr.flush()

    from ltlrl.learning.run_dir import new_folders

    with new_folders(args.out):
        summary = run_sweep(
            sweep.cells,
            args.out,
            jobs=args.jobs,
            ray=args.ray,
            models=sweep.models,
            spec={"file": str(args.sweep), **sweep.doc},
            force=args.force,
            retry_failed=args.retry_failed,
            log=None if args.quiet else log,
        )
    if summary["records"]:
        from ltlrl.reports.sweep_figure import summary_figure

        summary_figure(summary["records"], Path(args.out) / "summary.png")
    out = {k: v for k, v in summary.items() if k != "records"}
    out["results"] = str(Path(args.out) / "results.csv")
    if args.json:
        sys.stdout.write(json.dumps(out) + "\n")
    else:
        sys.stdout.write(
            f"{out['cells']} cells: {out['done']} done, {out['failed']} failed "
            f"({out['skipped']} kept from before, {out['ran']} run now) in "
            f"{out['seconds']:.1f} s\nwrote {out['results']} and "
            f"{Path(args.out) / 'summary.png'}\n"
        )
    return 0


MODEL_HELP = (
    "a model file (.json PL-MDP, .toml grid world, .prism, .drn Storm explicit) or a bundled "
    "example's name (case1, ...; 'ltlrl examples' lists them)"
)


def _add_learn_arguments(lp: argparse.ArgumentParser) -> None:
    lp.add_argument("model", metavar="MODEL", help=MODEL_HELP)
    lp.add_argument("--ltl", metavar="FORMULA", help="the task (default: the model file's)")
    from ltlrl.learning.settings import DEFAULT_SEED, RECIPES, add_arguments

    lp.add_argument(
        "--seed", type=seed_arg, default=None, help=f"seed of a fresh run (default {DEFAULT_SEED})"
    )
    lp.add_argument(
        "--out",
        metavar="DIR",
        help="write result.json, policy.csv, q.npz, curves.csv and a checkpoint here",
    )
    lp.add_argument(
        "--resume",
        metavar="DIR",
        help="continue the run saved in DIR (and "
        "save it there unless --out): without --episodes it finishes the run's "
        "own budget (e.g. after Ctrl-C), with --episodes N (Q-learning) it runs N "
        "more; a run that stopped by its own rule (converged, verified, settled) has "
        "nothing to do and is left as it is",
    )
    lp.add_argument(
        "--force", action="store_true", help="replace the run already in --out (refused otherwise)"
    )
    lp.add_argument("--json", action="store_true", help="machine-readable summary")
    lp.add_argument(
        "--recipe",
        choices=list(RECIPES),
        default=None,
        help="named settings, each flag below overriding one of them: "
        "bounded (the default: samples where the bounds on the values are apart, "
        "stops once the plan's certified lower bound is within --epsilon-gap of the "
        "upper bound on Pmax), model-based (explore every choice to m samples, then "
        "plan exactly on the learner's own estimate, and certify it), "
        "model-based-tight (more samples: also a tight bound on Pmax), robust (the "
        "best Q-learning), paper (Algorithm 2 as published: r_F 0.99, γ_F 0.9999, "
        "ε 1/episode, α 1/Count, Q 0, 2000 episodes), zeta-reach (Hahn et al. "
        "2019), kc (Shao & Kwiatkowska 2023); a resumed run keeps its own",
    )
    recipes_of = {
        name: ", ".join(n for n, r in RECIPES.items() if type(r) is cls)
        for name, cls in _learners().items()
    }
    lp.add_argument(
        "--learner",
        choices=list(recipes_of),
        default=None,
        help="the learner (its first recipe unless --recipe names one): "
        + "; ".join(f"{name}: {rs}" for name, rs in recipes_of.items()),
    )
    lp.add_argument(
        "--ldba",
        action="store_true",
        help="learn with the degeneralised LDBA (one accepting set) instead of "
        "the E-LDGBA, for the reward-density comparison",
    )
    lp.add_argument(
        "--no-verify",
        action="store_true",
        help="treat the model as a simulator only: no exact probabilities, no "
        "verified stop; the policy returned is the learner's own choice",
    )
    shared: set[str] = set()
    for name, cls in _learners().items():  # one group per learner, shared fields once
        group = lp.add_argument_group(f"{name} settings (default: the recipe's)")
        shared |= set(add_arguments(group, cls, skip=shared))
    from ltlrl.learning.settings import Sampling

    add_arguments(lp.add_argument_group("samples"), Sampling)
    lp.add_argument("--const", metavar="N=V,...", help="PRISM constants")
    from ltlrl.progress import MODES

    lp.add_argument(
        "--progress",
        choices=[m for m in MODES if m != "terminal"],
        default="auto",
        help="auto (the default): a bar on a terminal, else a plain line every few "
        "seconds once the run is long; plain: plain lines for a log; off: none",
    )
    lp.add_argument("--quiet", action="store_true", help="no progress (--progress off)")


def _verb(argv: Sequence[str]) -> str:
    """The verb of a command line ('' if none): the first word not an option."""
    return next((a for a in argv if not a.startswith("-")), "")


def _add_certify_assumption(ce: argparse.ArgumentParser) -> None:
    """``certify``'s p_min and δ, spelled and defaulted as the model-based learner's."""
    from ltlrl.learning.settings import ModelBased

    own = {f.name: f for f in dataclasses.fields(ModelBased)}  # the learner's defaults
    ce.add_argument(
        "--p-min",
        type=float,
        default=own["p_min"].default,
        help=f"{own['p_min'].metadata['help']} (default {own['p_min'].default:g})",
    )
    # The old spelling, still read.
    ce.add_argument(
        "--pmin", dest="p_min", type=float, default=argparse.SUPPRESS, help=argparse.SUPPRESS
    )
    ce.add_argument(
        "--delta",
        type=float,
        default=own["delta"].default,
        help=f"confidence 1 - DELTA (default {own['delta'].default:g})",
    )


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser of every verb; with ``only``, the other verbs' own arguments are left
    out (they are not needed to parse that verb, and ``learn``'s are slow to build)."""
    p = _Parser(
        prog="ltlrl",
        description="LTL control with maximum probabilistic satisfaction: translate, check, learn.",
    )
    p.add_argument("--version", action="version", version=f"ltlrl {__version__}")
    sub = p.add_subparsers(dest="verb", metavar="VERB", parser_class=_Parser)
    sub.required = True
    t = sub.add_parser(
        "translate",
        help="LTL formula -> LDGBA (text, HOA, DOT or JSON)",
        description="Translate an LTL formula (Spot syntax) to a "
        "limit-deterministic generalized Büchi automaton.",
    )
    t.add_argument(
        "formula",
        metavar="FORMULA",
        help='e.g. "G F Base1 & G F Base2 & G !Obs", or a .ltl file holding one',
    )
    t.add_argument("--format", choices=["text", "hoa", "dot", "json"], default="text")
    t.add_argument("--json", action="store_true", help="same as --format json")
    t.add_argument(
        "--no-selector",
        action="store_true",
        help="guess every fixpoint at each jump (plain Master-Theorem construction)",
    )
    t.set_defaults(func=_cmd_translate)
    c = sub.add_parser(
        "check",
        help="exact maximum satisfaction probability of a task",
        description="Exact analysis of MODEL (.json PL-MDP, .toml grid world, "
        ".prism, .drn) against an LTL task: Pmax, product and automaton sizes.",
    )
    c.add_argument("model", metavar="MODEL", help=MODEL_HELP)
    c.add_argument("--ltl", metavar="FORMULA", help="the task (default: the model file's)")
    c.add_argument("--json", action="store_true", help="machine-readable summary")
    c.add_argument(
        "--each-state",
        action="store_true",
        help="Pmax from every MDP state (a grid for grid worlds)",
    )
    c.add_argument("--const", metavar="N=V,...", help="PRISM constants")
    c.add_argument(
        "--precision",
        type=float,
        metavar="EPS",
        help="relative width of the sound bounds on Pmax "
        "(default: ltlrl.analysis.reachability.PRECISION, 1e-6)",
    )
    c.add_argument(
        "--policy",
        metavar="RUN_DIR",
        help="also the exact probability of the "
        "policy saved by 'ltlrl learn --out RUN_DIR', for the task it was learned for",
    )
    c.add_argument(
        "--quiet",
        action="store_true",
        help="no progress line on stderr (there is none when it is not a terminal)",
    )
    c.set_defaults(func=_cmd_check)
    ce = sub.add_parser(
        "certify",
        help="a bound on a saved policy's probability from samples alone",
        description="Certify the policy saved by 'ltlrl "
        "learn --out RUN_DIR' by sampling MODEL as a simulator only: a lower "
        "bound on its satisfaction probability and an upper bound on Pmax, "
        "holding with probability >= 1 - DELTA if every non-zero transition "
        "and label probability is >= P_MIN (ltlrl.certificate).",
    )
    ce.add_argument("model", metavar="MODEL", help=MODEL_HELP)
    ce.add_argument("--policy", metavar="RUN_DIR", required=True)
    ce.add_argument("--ltl", metavar="FORMULA", help=argparse.SUPPRESS)  # only the run's own
    if only in (None, "certify"):  # the defaults are the learner's (settings: numpy)
        _add_certify_assumption(ce)
    ce.add_argument(
        "--samples",
        type=int,
        default=None,
        metavar="N",
        help="samples per choice (default: what P_MIN and DELTA need)",
    )
    ce.add_argument("--seed", type=seed_arg, default=0)
    ce.add_argument("--json", action="store_true", help="machine-readable summary")
    ce.add_argument("--const", metavar="N=V,...", help="PRISM constants")
    ce.set_defaults(func=_cmd_certify)
    lp = sub.add_parser(
        "learn",
        help="learn a policy for a task from samples, then check it",
        description="Learn a policy for an LTL task on MODEL from samples, "
        "over the EP-MDP: by default by sampling where certified bounds on the "
        "values are apart and planning on the learner's own estimate until the "
        "bounds meet (--recipe bounded; --recipe model-based explores every choice "
        "first), or by Q-learning (the paper's Algorithm 2 and its peers: --recipe "
        "robust, paper, zeta-reach, kc). Unless --no-verify, the model is also used "
        "to report the exact probability of the learned policy beside Pmax.",
    )
    if only in (None, "learn"):  # its flags come from the learners' settings (slow import)
        _add_learn_arguments(lp)
    lp.set_defaults(func=_cmd_learn)
    pl = sub.add_parser(
        "plot",
        help="figures of an ltlrl learn --out result on a grid world",
        description="Heat maps of exact Pmax and learned U with policy arrows, "
        "a trajectory, the learning curve and the automaton (DOT), written to "
        "RESULT_DIR/figures/.",
    )
    pl.add_argument("run", metavar="RESULT_DIR")
    pl.add_argument(
        "--model",
        help="the model file or bundled example's name (default: the one recorded in result.json)",
    )
    pl.add_argument("--steps", type=int, default=25, help="trajectory length (default 25)")
    pl.add_argument("--seed", type=seed_arg, default=0)
    pl.add_argument(
        "--exact",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="the exact panels: Pmax and the learned policy's probability per "
        "start cell (default: up to 20,000 states; --no-exact skips the exact "
        "analysis, most of the time on a big grid)",
    )
    pl.add_argument(
        "--quiet",
        action="store_true",
        help="no progress line on stderr (there is none when it is not a terminal)",
    )
    pl.set_defaults(func=_cmd_plot)
    rp = sub.add_parser(
        "reproduce",
        help="the paper's results beside the published values",
        description="Reproduce the paper's results with figures and a "
        "report.md (example1, case1-3, office, reward-density, scalability, and a "
        "page of learning curves; 'all' runs them all).",
    )
    rp.add_argument(
        "case",
        choices=[
            "all",
            "example1",
            "case1",
            "case2",
            "case3",
            "office",
            "reward-density",
            "scalability",
        ],
    )
    rp.add_argument(
        "--jobs",
        type=int,
        default=1,
        help="processes: every independent part "
        "(each case, each row of the scalability table) runs in one of them; the "
        "report does not depend on it",
    )
    rp.add_argument(
        "--ray",
        metavar="ADDRESS",
        default=None,
        help="run reward-density's sweep on a Ray cluster (an address, 'auto' or "
        "'local'; needs pip install 'ltlrl[cluster]')",
    )
    rp.add_argument(
        "--quiet",
        action="store_true",
        help="no progress line on stderr (there is none when it is not a terminal)",
    )
    rp.add_argument("--out", required=True, metavar="DIR")
    rp.add_argument("--seed", type=seed_arg, default=0)
    rp.add_argument("--episodes", type=int, help="learning budget per run")
    rp.set_defaults(func=_cmd_reproduce)
    sw = sub.add_parser(
        "sweep",
        help="many learning runs (models x tasks x recipes x seeds x settings), one table",
        description="Run the cells of SWEEP.toml "
        "(models x tasks x recipes x automata x seeds x [vary] settings; "
        "format: 'python3 -m pydoc ltlrl.sweep.spec'), each learned with the "
        "model as a simulator only and its policy scored exactly, into DIR: "
        "one record per cell (DIR/cells; a rerun skips the cells done), "
        "results.csv (and .parquet with pyarrow), summary.png. A failing cell "
        "is recorded with its error and the others go on.",
    )
    sw.add_argument("sweep", metavar="SWEEP.toml")
    sw.add_argument("--out", required=True, metavar="DIR")
    sw.add_argument(
        "--jobs",
        type=int,
        default=1,
        help="worker processes (default 1: this "
        "process); with --ray local, the CPUs of the local Ray instance",
    )
    sw.add_argument(
        "--ray",
        metavar="ADDRESS",
        default=None,
        help="run the cells as Ray tasks: 'auto' (the running cluster), an "
        "address (ray://host:10001), or 'local' (start a local instance); "
        "needs pip install 'ltlrl[cluster]'",
    )
    sw.add_argument(
        "--retry-failed", action="store_true", help="run the failed cells of an earlier run again"
    )
    sw.add_argument(
        "--force",
        action="store_true",
        help="reuse DIR although it holds another sweep (its records dropped)",
    )
    sw.add_argument("--json", action="store_true", help="machine-readable summary")
    sw.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    sw.set_defaults(func=_cmd_sweep)
    ex = sub.add_parser(
        "examples",
        help="list the bundled example models",
        description="The bundled models (the paper's example 1, cases 1-3 "
        "and the office), shipped inside the package: give a name wherever "
        "a model file goes, e.g. 'ltlrl learn case1'.",
    )
    ex.add_argument("--json", action="store_true", help="machine-readable list")
    ex.set_defaults(func=_cmd_examples)
    return p


def _drop_stdout() -> None:
    """Point standard output at /dev/null, so that the interpreter's last flush of what
    could not be written (a closed pipe, a full disk) stays silent."""
    try:
        fd = sys.stdout.fileno()
        devnull = os.open(os.devnull, os.O_WRONLY)
    except (AttributeError, OSError, ValueError):
        return
    os.dup2(devnull, fd)
    os.close(devnull)


def _stdout_broken() -> bool:
    try:
        sys.stdout.flush()
    except OSError:
        return True
    return False


REPORT = (
    "ltlrl: internal error: this is a bug in ltlrl {version}, not a problem with "
    "your input; please report it with the command line and the traceback above"
)


def run() -> None:
    """The ``ltlrl`` command: :func:`main` as the process's exit status."""
    exit_status(main())


def main(argv: Sequence[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        with redelivered():  # a Ctrl-C while numba compiles is not lost in its callbacks
            args = build_parser(only=_verb(argv)).parse_args(argv)  # imports: Ctrl-C too
            status = args.func(args)
        sys.stdout.flush()  # a write error shows here, not at interpreter exit
        return status
    except LtlrlError as exc:  # the user's input or data (UsageError included)
        sys.stderr.write(f"ltlrl: error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("ltlrl: interrupted\n")
        return INTERRUPTED
    except BrokenPipeError:  # e.g. `ltlrl translate ... | head -1`
        _drop_stdout()
        return 141
    except OSError as exc:  # the system's: a full disk, an unwritable --out, ...
        if exc.filename:
            what = f"cannot use {exc.filename}: {exc.strerror or exc}"
        else:  # no file named: standard output (a full disk, a closed terminal)
            _stdout_broken()
            _drop_stdout()
            what = f"cannot write the output: {exc.strerror or exc}"
        sys.stderr.write(f"ltlrl: error: {what}\n")
        return 2
    except Exception as exc:
        if _interrupted(exc):
            sys.stderr.write("ltlrl: interrupted\n")
            return INTERRUPTED
        import traceback

        traceback.print_exc()
        sys.stderr.write(REPORT.format(version=__version__) + "\n")
        return 1


def _interrupted(exc: BaseException) -> bool:
    """Whether a Ctrl-C caused ``exc``: one during a class's creation (an import) reaches
    here as the RuntimeError "Error calling __set_name__" around the KeyboardInterrupt."""
    seen: BaseException | None = exc
    for _ in range(10):
        seen = seen.__cause__ or seen.__context__ if seen is not None else None
        if seen is None:
            return False
        if isinstance(seen, KeyboardInterrupt):
            return True
    return False


if __name__ == "__main__":
    sys.exit(main())
