"""Labels from a user's labelling function, and one clear error for each bad one."""

from __future__ import annotations

import gymnasium
import pytest

from ltlrl.envs import LabelerError, LabelReader
from ltlrl.errors import UnknownPropositionError
from ltlrl.models.toytext import toytext_labeler


def test_bitmasks_over_the_vocabulary():
    read = LabelReader(lambda obs, info: {"b"} if obs else {"a", "b"}, ("a", "b"))
    assert read(0, {}) == 0b11 and read(1, {}) == 0b10
    lab = toytext_labeler(gymnasium.make("FrozenLake-v1"))
    read = LabelReader(lab)  # the built-in labeller carries its vocabulary
    assert read.props == ("start", "frozen", "hole", "goal")
    assert read(0, {}) == 0b0001 and read(5, {}) == 0b0100 and read(15, {}) == 0b1000


def test_bad_labelers():
    def boom(obs, info):
        raise KeyError(obs)

    with pytest.raises(LabelerError, match=r"raised KeyError: 3 \(observation 3\)"):
        LabelReader(boom, ("a",))(3, {})
    with pytest.raises(LabelerError, match="unknown proposition 'c' for observation 0"):
        LabelReader(lambda o, i: {"c"}, ("a", "b"))(0, {})
    with pytest.raises(LabelerError, match="must return a set of proposition names"):
        LabelReader(lambda o, i: "a", ("a",))(0, {})
    with pytest.raises(LabelerError, match="give the labeler's propositions"):
        LabelReader(lambda o, i: set())
    with pytest.raises(LabelerError, match="must be callable"):
        LabelReader("goal", ("goal",))
    with pytest.raises(UnknownPropositionError, match="'goal', which the labeler never"):
        LabelReader(lambda o, i: set(), ("a",)).check_task(["a", "goal"])
