"""Gymnasium environments and ltlrl: labels from a user's function, toy-text maps with
the PL-MDP's conventions (:mod:`.absorbing`), and ltlrl's learners on an environment's own
``step`` (:mod:`.blackbox`, :func:`learn_env`)."""

from ltlrl.envs.absorbing import Absorbing, CliffFall, toytext_env
from ltlrl.envs.labeling import Labeler, LabelerError, LabelReader

__all__ = ["Absorbing", "CliffFall", "EnvError", "EnvSimulator", "LabelReader", "Labeler",
           "LabelerError", "learn_env", "toytext_env"]


def __getattr__(name: str):  # the learners (numba) only when asked for
    if name in ("EnvError", "EnvSimulator", "learn_env"):
        from ltlrl.envs import blackbox

        return getattr(blackbox, name)
    raise AttributeError(f"module 'ltlrl.envs' has no attribute {name!r}")
