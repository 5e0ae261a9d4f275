"""From a model and an LTL task to the EP-MDP that the analyses work on."""

from __future__ import annotations

from ltlrl.automata import task_automaton
from ltlrl.automata.ldgba import LDGBA
from ltlrl.logic import Formula
from ltlrl.models.plmdp import PLMDP
from ltlrl.product import EPMDP, build_product

Task = str | Formula | LDGBA
__all__ = ["Task", "task_automaton", "task_product"]


def task_product(model: PLMDP, task: Task, *, frontier: bool = True) -> EPMDP:
    """``build_product(model, translate(task), frontier=frontier)``."""
    return build_product(model, task_automaton(task), frontier=frontier)
