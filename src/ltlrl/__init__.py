"""ltlrl: reinforcement learning of LTL tasks with maximum probabilistic satisfaction."""

from ltlrl.analysis import max_probability, policy_probability
from ltlrl.automata import LDGBA, read_hoa, translate
from ltlrl.learning import LearningResult
from ltlrl.logic import Formula, parse
from ltlrl.models import PLMDP, ModelError, load_model
from ltlrl.product import EPMDP, build_product
from ltlrl.verify import learn

__version__ = "0.1.0"
__all__ = [
    "EPMDP", "LDGBA", "PLMDP", "Formula", "LearningResult", "ModelError", "build_product",
    "learn", "load_model",
    "max_probability", "parse", "policy_probability", "read_hoa", "translate", "__version__",
]
