"""Gymnasium environments and ltlrl: labels from a user's function, toy-text maps with
the PL-MDP's conventions (:mod:`.absorbing`), and :class:`ProductEnv`, any environment
times a task's automaton for other RL libraries (:mod:`.product_env`)."""

from ltlrl.envs.absorbing import Absorbing, CliffFall, toytext_env
from ltlrl.envs.labeling import Labeler, LabelerError, LabelReader
from ltlrl.envs.product_env import ProductEnv

__all__ = ["Absorbing", "CliffFall", "LabelReader", "Labeler", "LabelerError", "ProductEnv",
           "toytext_env"]
