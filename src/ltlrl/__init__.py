"""ltlrl: reinforcement learning of LTL tasks with maximum probabilistic satisfaction."""

from ltlrl.automata import LDGBA, read_hoa, translate
from ltlrl.logic import Formula, parse

__version__ = "0.1.0"
__all__ = ["LDGBA", "Formula", "parse", "read_hoa", "translate", "__version__"]
