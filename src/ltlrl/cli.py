"""The ``ltlrl`` command line.

Every verb takes ``--json`` for a machine-readable summary on stdout. Bad input exits
with status 2 and one line on stderr naming the problem; there is never a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from ltlrl import __version__
from ltlrl.atomic import atomic_write
from ltlrl.automata.translation import TranslationLimitError, translate
from ltlrl.logic.formula import Formula
from ltlrl.logic.parser import LTLSyntaxError, parse


class UsageError(Exception):
    """Bad input from the user: reported on one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, status 2, as for every other bad input
        self.exit(2, f"ltlrl: error: {message} (see 'ltlrl {self.prog.split()[-1]} --help')\n"
                  if " " in self.prog else f"ltlrl: error: {message} (see 'ltlrl --help')\n")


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
    formula = read_formula(args.formula)
    t0 = time.perf_counter()
    try:
        aut = translate(formula, selector=not args.no_selector)
    except TranslationLimitError as exc:
        raise UsageError(str(exc)) from None
    seconds = time.perf_counter() - t0
    fmt = "json" if args.json else args.format
    if fmt == "json":
        out = {"formula": str(formula), "aps": list(aut.aps), **aut.stats(),
               "seconds": round(seconds, 6)}
        sys.stdout.write(json.dumps(out) + "\n")
    elif fmt == "hoa":
        sys.stdout.write(aut.to_hoa())
    elif fmt == "dot":
        sys.stdout.write(aut.to_dot())
    else:
        sys.stdout.write(aut.to_text())
    return 0


def _load_model(path: str, constants: str | None):
    from ltlrl.models import ModelError, load_model

    try:
        return load_model(path, constants=constants)
    except ModelError as exc:
        raise UsageError(str(exc)) from None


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
        raise UsageError(f"the task mentions {', '.join(map(repr, unknown))}, which "
                         f"{path} never labels (its propositions: {known})")
    return formula


def _grid_text(model, values) -> str:
    g = model.grid
    cells = [["#" if (r, c) in set(g.obstacles) else "." for c in range(g.cols)]
             for r in range(g.rows)]
    for s, v in enumerate(values):
        cells[int(g.cell_row[s])][int(g.cell_col[s])] = f"{v:.4g}"
    width = max(len(x) for row in cells for x in row)
    lines = ["row\\col " + " ".join(f"{c:>{width}}" for c in range(g.cols))]
    for r, row in enumerate(cells):
        lines.append(f"{r:>7} " + " ".join(f"{x:>{width}}" for x in row))
    return "\n".join(lines) + "\n(row 0 at the top)\n"


def _cmd_check(args: argparse.Namespace) -> int:
    from ltlrl.analysis import max_probability, max_probability_each_state

    t0 = time.perf_counter()
    model = _load_model(args.model, args.const)
    task = _task_of(model, args.ltl, args.model)
    try:
        result = max_probability(model, task)
        each = max_probability_each_state(model, task) if args.each_state else None
    except TranslationLimitError as exc:
        raise UsageError(str(exc)) from None
    seconds = time.perf_counter() - t0
    prod = result.product
    out = {
        "model": args.model, "task": str(task), "pmax": float(result.pmax),
        "product_states": int(prod.num_states), "product_choices": int(prod.num_choices),
        "automaton_states": int(prod.automaton.num_states),
        "acceptance_sets": int(prod.automaton.acceptance_sets),
        "mdp_states": int(model.num_states), "seconds": round(seconds, 6),
    }
    if each is not None:
        out["each_state"] = {name: float(v) for name, v in zip(model.state_names, each)}
    if args.json:
        sys.stdout.write(json.dumps(out) + "\n")
        return 0
    sys.stdout.write(
        f"model: {args.model} ({model.num_states} states)\n"
        f"task: {task}\n"
        f"Pmax from the initial state: {result.pmax:.10g}\n"
        f"automaton: {out['automaton_states']} states, {out['acceptance_sets']} acceptance sets\n"
        f"product: {out['product_states']} states, {out['product_choices']} choices\n"
        f"time: {seconds:.3f} s\n")
    if each is not None:
        sys.stdout.write("Pmax from each state:\n")
        if model.grid is not None:
            sys.stdout.write(_grid_text(model, each))
        else:
            for name, v in zip(model.state_names, each):
                sys.stdout.write(f"  {name}: {v:.10g}\n")
    return 0


def _write_outputs(out: Path, result, model, task, summary: dict) -> None:
    """result.json, policy.csv, q.npz, curves.csv and checkpoint.npz, each atomic."""
    import csv
    import io

    import numpy as np

    out.mkdir(parents=True, exist_ok=True)
    atomic_write(out / "result.json",
                  lambda fh: fh.write((json.dumps(summary, indent=1) + "\n").encode()))
    spec = result.spec
    keys = np.arange(result.q.shape[0])
    s, li, q, T = spec.decode(keys)

    def write_q(fh):
        extra = {} if result.best_policy is None else {"best_policy": result.best_policy}
        np.savez_compressed(fh, q=result.q, counts=result.counts, policy=result.policy,
                            state=s, label=spec.labels[li], automaton_state=q, frontier=T,
                            **extra)

    atomic_write(out / "q.npz", write_q)
    visited = result.counts.sum(axis=1) > 0 if result.counts.ndim == 2 else result.counts > 0
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["state", "label", "automaton_state", "frontier", "action", "q_value"])
    for k in np.nonzero(visited)[0]:
        label = "{" + ",".join(sorted(model.label_names(int(spec.labels[li[k]])))) + "}"
        frontier = "{" + ",".join(str(i) for i in range(spec.acceptance_sets)
                                  if T[k] >> i & 1) + "}"
        w.writerow([model.state_names[s[k]], label, int(q[k]), frontier,
                    spec.action_name(int(s[k]), int(q[k]), int(result.policy[k])),
                    f"{result.q[k, result.policy[k]]:.6g}"])
    atomic_write(out / "policy.csv", lambda fh: fh.write(buf.getvalue().encode()))
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["episode", "steps", "reward", "accepting_steps", "value"])
    for i, row in enumerate(zip(result.curve_steps, result.curve_reward,
                                result.curve_accepting, result.curve_value), start=1):
        w.writerow([i, int(row[0]), f"{row[1]:.6g}", int(row[2]), f"{row[3]:.8g}"])
    atomic_write(out / "curves.csv", lambda fh: fh.write(buf.getvalue().encode()))
    if len(result.check_episode):
        buf = io.StringIO()
        w = csv.writer(buf)
        w.writerow(["episode", "steps", "policy_probability"])
        for e, st, pr in zip(result.check_episode, result.check_steps, result.check_probability):
            w.writerow([int(e), int(st), f"{pr:.10g}"])
        atomic_write(out / "checkpoints.csv", lambda fh: fh.write(buf.getvalue().encode()))
    result.state.save(out / "checkpoint.npz")  # atomic by itself


def _cmd_learn(args: argparse.Namespace) -> int:
    from ltlrl.learning import RECIPES, learn

    model = _load_model(args.model, args.const)
    task = _task_of(model, args.ltl, args.model)
    options = dict(RECIPES[args.recipe])
    for name in ("episodes", "r_f", "gamma_f", "epsilon", "alpha", "check_every", "target",
                 "tolerance", "window"):
        value = getattr(args, name)
        if value is not None:
            if name in ("epsilon", "alpha"):
                try:
                    value = float(value)
                except ValueError:
                    pass
            options[name] = value
    if args.counterfactual is not None:
        options["counterfactual"] = args.counterfactual
    if options.get("target") == 0:
        options["target"] = None
    if args.steps is not None:
        options["steps"] = args.steps
    if options.get("steps") is None and model.horizon is None:
        raise UsageError(f"{args.model} records no episode length; give one with --steps")
    resume = None
    out = Path(args.out) if args.out else None
    if args.resume:
        resume = Path(args.resume) / "checkpoint.npz"
        if not resume.is_file():
            raise UsageError(f"no checkpoint to resume in {args.resume} (expected {resume})")
        out = out or Path(args.resume)
    if out is not None:  # fail now, not after the learning
        out.mkdir(parents=True, exist_ok=True)
    bar = None
    if not args.quiet:
        from tqdm import tqdm

        bar = tqdm(total=options.get("episodes"), unit="ep", file=sys.stderr,
                   dynamic_ncols=True, leave=True)

    def progress(p) -> None:
        if bar is None:
            return
        bar.total = p.episodes_target
        bar.n = p.episode
        best = "-" if p.best_probability is None else f"{p.best_probability:.4f}"
        bar.set_postfix_str(f"eps={p.epsilon:.3g} U(x0)={p.value:.4f} "
                            f"steps/s={p.steps_per_second / 1e6:.1f}M best P={best}", refresh=False)
        bar.refresh()

    target_task = task
    if args.ldba:  # the paper's Fig. 4 baseline: one accepting set (round counter)
        from ltlrl.automata.degeneralize import degeneralize

        target_task = degeneralize(translate(task))
    try:
        result = learn(model, target_task, seed=args.seed, callback=progress, resume=resume,
                       verify=not args.no_verify, **options)
    except (ValueError, TypeError) as exc:
        raise UsageError(str(exc)) from None
    finally:
        if bar is not None:
            bar.close()
    summary = {
        "model": args.model, "model_file": str(Path(args.model).resolve()), "task": str(task),
        "estimated_probability": float(result.estimated_probability),
        "policy_probability": None if result.policy_probability is None
        else float(result.policy_probability),
        "best_probability": None if result.best_probability is None
        else float(result.best_probability),
        "best_episode": None if result.best_episode is None else int(result.best_episode),
        "pmax": None if result.pmax is None else float(result.pmax),
        "episodes": int(result.episodes), "steps": int(result.steps),
        "steps_per_second": float(result.steps_per_second),
        "seconds": round(float(result.seconds), 6), "stop_reason": result.stop_reason,
        "seed": args.seed, "recipe": args.recipe, "ldba": bool(args.ldba),
        "acceptance_sets": int(result.spec.acceptance_sets),
    }
    if out is not None:
        _write_outputs(out, result, model, task, summary)
    if args.json:
        sys.stdout.write(json.dumps(summary) + "\n")
    else:
        def fmt(v):
            return "-" if v is None else f"{v:.6g}"
        sys.stdout.write(
            f"task: {task}\nstopped: {result.stop_reason} after {result.episodes} episodes, "
            f"{result.steps} steps ({result.steps_per_second / 1e6:.1f} M steps/s, "
            f"{result.seconds:.2f} s)\n"
            f"learned value U(x0): {fmt(summary['estimated_probability'])}   (the learner's "
            "own estimate: tends to the probability only as learning converges)\n"
            f"exact probability of the greedy policy: {fmt(summary['policy_probability'])}"
            f"   (Pmax {fmt(summary['pmax'])})\n"
            + (f"wrote {out}/result.json, policy.csv, q.npz, curves.csv, checkpoint.npz\n"
               if out is not None else ""))
    if result.stop_reason == "interrupted":
        where = f"; resume with --resume {out}" if out is not None else ""
        sys.stderr.write(f"ltlrl: interrupted{where}\n")
        return 130
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from ltlrl.models import ModelError
    from ltlrl.reports.run_figures import plot_run

    run = Path(args.run)
    if not (run / "result.json").is_file() or not (run / "q.npz").is_file():
        raise UsageError(f"{args.run} holds no ltlrl learn result (result.json, q.npz)")
    try:
        written = plot_run(run, model_path=args.model, steps=args.steps, seed=args.seed)
    except (ModelError, ValueError) as exc:
        raise UsageError(str(exc)) from None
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
    report = reproduce(cases, args.out, seed=args.seed, episodes=args.episodes, jobs=args.jobs)
    sys.stdout.write(f"wrote {report} and its figures\n")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="ltlrl", description="LTL control with maximum probabilistic "
                "satisfaction: translate, check, learn.")
    p.add_argument("--version", action="version", version=f"ltlrl {__version__}")
    sub = p.add_subparsers(dest="verb", metavar="VERB", parser_class=_Parser)
    sub.required = True
    t = sub.add_parser("translate", help="LTL formula -> LDGBA (text, HOA, DOT or JSON)",
                       description="Translate an LTL formula (Spot syntax) to a "
                       "limit-deterministic generalized Büchi automaton.")
    t.add_argument("formula", metavar="FORMULA",
                   help='e.g. "G F Base1 & G F Base2 & G !Obs", or a .ltl file holding one')
    t.add_argument("--format", choices=["text", "hoa", "dot", "json"], default="text")
    t.add_argument("--json", action="store_true", help="same as --format json")
    t.add_argument("--no-selector", action="store_true",
                   help="guess every fixpoint at each jump (plain Master-Theorem construction)")
    t.set_defaults(func=_cmd_translate)
    c = sub.add_parser("check", help="exact maximum satisfaction probability of a task",
                       description="Exact analysis of MODEL (.json PL-MDP, .toml grid world, "
                       ".prism) against an LTL task: Pmax, product and automaton sizes.")
    c.add_argument("model", metavar="MODEL")
    c.add_argument("--ltl", metavar="FORMULA", help="the task (default: the model file's)")
    c.add_argument("--json", action="store_true", help="machine-readable summary")
    c.add_argument("--each-state", action="store_true",
                   help="Pmax from every MDP state (a grid for grid worlds)")
    c.add_argument("--const", metavar="N=V,...", help="PRISM constants")
    c.set_defaults(func=_cmd_check)
    lp = sub.add_parser("learn", help="Q-learning of a task (the paper's Algorithm 2), verified",
                        description="Learn a policy for an LTL task on MODEL by Q-learning over "
                        "the EP-MDP; when the model is known, report the exact probability of "
                        "the learned policy beside Pmax.")
    lp.add_argument("model", metavar="MODEL")
    lp.add_argument("--ltl", metavar="FORMULA", help="the task (default: the model file's)")
    lp.add_argument("--episodes", type=int, help="episode budget (robust 50000, paper 2000)")
    lp.add_argument("--steps", type=int, help="episode length τ (default: the model file's)")
    lp.add_argument("--seed", type=int, default=0)
    lp.add_argument("--out", metavar="DIR", help="write result.json, policy.csv, q.npz, "
                    "curves.csv and a checkpoint here")
    lp.add_argument("--resume", metavar="DIR", help="continue the run saved in DIR")
    lp.add_argument("--json", action="store_true", help="machine-readable summary")
    lp.add_argument("--recipe", choices=["robust", "paper"], default="robust",
                    help="robust (default): settings that reach 0.99·Pmax on every bundled "
                    "example, stopping once verified; paper: the paper's Algorithm 2 settings "
                    "(r_F 0.99, γ_F 0.9999, ε 1/episode, α 1/Count, Q 0, 2000 episodes)")
    lp.add_argument("--ldba", action="store_true",
                    help="learn with the degeneralised LDBA (one accepting set) instead of "
                    "the E-LDGBA, for the reward-density comparison")
    cf = lp.add_mutually_exclusive_group()
    cf.add_argument("--counterfactual", dest="counterfactual", action="store_const",
                    const=True, help="update every reachable (q, T) from each sampled MDP "
                    "transition (on in the robust recipe)")
    cf.add_argument("--no-counterfactual", dest="counterfactual", action="store_const",
                    const=False, help="update only the visited (q, T)")
    lp.add_argument("--r-f", dest="r_f", type=float, help="r_F (robust 0.9999, paper 0.99)")
    lp.add_argument("--gamma-f", dest="gamma_f", type=float,
                    help="γ_F (robust 1-1e-8, paper 0.9999)")
    lp.add_argument("--epsilon", help="exploration: 'inverse' (1/episode), "
                    "'exponential:START,DECAY,MIN' or a constant (robust 0.1)")
    lp.add_argument("--alpha", help="learning rate: 'inverse' (1/Count), 'power:W', "
                    "'exponential:START,DECAY,MIN' (per episode) or a constant (robust "
                    "exponential:0.1,0.9998,0.001)")
    lp.add_argument("--check-every", dest="check_every", type=int,
                    help="exact probability of the greedy policy every N episodes")
    lp.add_argument("--target", type=float,
                    help="stop once the exact probability reaches TARGET · Pmax (robust "
                    "0.99; 0: never)")
    lp.add_argument("--tolerance", type=float,
                    help="converged when U(x0) moved less than this over --window episodes "
                    "(0: never; robust 0, paper 1e-3)")
    lp.add_argument("--window", type=int, help="convergence window in episodes (default 1000)")
    lp.add_argument("--no-verify", action="store_true",
                    help="treat the model as a simulator only (no exact probabilities)")
    lp.add_argument("--const", metavar="N=V,...", help="PRISM constants")
    lp.add_argument("--quiet", action="store_true", help="no progress bar")
    lp.set_defaults(func=_cmd_learn)
    pl = sub.add_parser("plot", help="figures of an ltlrl learn --out result on a grid world",
                        description="Heat maps of exact Pmax and learned U with policy arrows, "
                        "a trajectory, the learning curve and the automaton (DOT), written to "
                        "RESULT_DIR/figures/.")
    pl.add_argument("run", metavar="RESULT_DIR")
    pl.add_argument("--model", help="the model file (default: the one recorded in result.json)")
    pl.add_argument("--steps", type=int, default=25, help="trajectory length (default 25)")
    pl.add_argument("--seed", type=int, default=0)
    pl.set_defaults(func=_cmd_plot)
    rp = sub.add_parser("reproduce", help="the paper's results beside the published values",
                        description="Reproduce the paper's results with figures and a "
                        "report.md (example1, case1-3, office, reward-density, scalability, and a "
                        "page of learning curves; 'all' runs them all).")
    rp.add_argument("case", choices=["all", "example1", "case1", "case2", "case3", "office",
                                     "reward-density", "scalability"])
    rp.add_argument("--jobs", type=int, default=1, help="processes for the reward-density runs")
    rp.add_argument("--out", required=True, metavar="DIR")
    rp.add_argument("--seed", type=int, default=0)
    rp.add_argument("--episodes", type=int, help="learning budget per run")
    rp.set_defaults(func=_cmd_reproduce)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except UsageError as exc:
        sys.stderr.write(f"ltlrl: error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("ltlrl: interrupted\n")
        return 130
    except (FileNotFoundError, FileExistsError, PermissionError, NotADirectoryError,
            IsADirectoryError) as exc:  # e.g. an --out that cannot be a directory
        where = f" {exc.filename}" if exc.filename else ""
        sys.stderr.write(f"ltlrl: error: cannot use{where}: {exc.strerror or exc}\n")
        return 2
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    sys.exit(main())
