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
