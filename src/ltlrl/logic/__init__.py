"""LTL formulas: values, parser, negation normal form, lasso semantics."""

from ltlrl.logic.formula import (
    And,
    Equiv,
    F,
    Formula,
    G,
    Implies,
    M,
    Not,
    Or,
    R,
    U,
    W,
    X,
    Xor,
    ap,
    ff,
    tt,
)
from ltlrl.logic.nnf import is_cosafety, is_safety, nnf
from ltlrl.logic.parser import LTLSyntaxError, parse
from ltlrl.logic.semantics import evaluate_lasso, holds_lasso

__all__ = [
    "F",
    "G",
    "M",
    "R",
    "U",
    "W",
    "X",
    "And",
    "Equiv",
    "Formula",
    "Implies",
    "Not",
    "Or",
    "Xor",
    "ap",
    "ff",
    "tt",
    "is_cosafety",
    "is_safety",
    "nnf",
    "LTLSyntaxError",
    "parse",
    "evaluate_lasso",
    "holds_lasso",
]
