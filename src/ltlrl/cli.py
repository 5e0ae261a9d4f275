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
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    sys.exit(main())
