"""Gymnasium environments and ltlrl: labels from a user's function, toy-text maps with
the PL-MDP's conventions (:mod:`.absorbing`)."""

from ltlrl.envs.absorbing import Absorbing, CliffFall, toytext_env
from ltlrl.envs.labeling import Labeler, LabelerError, LabelReader

__all__ = ["Absorbing", "CliffFall", "LabelReader", "Labeler", "LabelerError", "toytext_env"]
