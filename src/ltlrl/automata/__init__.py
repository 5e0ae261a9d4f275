"""Automata: the LDGBA value, the LTL → LDGBA translation, HOA input and output."""

from ltlrl.automata.hoa import HOAError, read_hoa, write_hoa
from ltlrl.automata.ldgba import LDGBA, Edge
from ltlrl.automata.output import FORMATS, save, to_str
from ltlrl.automata.translation import task_automaton, translate

__all__ = [
    "LDGBA",
    "Edge",
    "task_automaton",
    "translate",
    "read_hoa",
    "write_hoa",
    "HOAError",
    "FORMATS",
    "to_str",
    "save",
]
