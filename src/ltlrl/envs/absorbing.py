"""Gymnasium wrappers that give an environment the PL-MDP's view of its end.

A PL-MDP has no end: a Gymnasium environment does. :class:`Absorbing` makes every
terminal state absorbing, as ltlrl's models have it (and as the toy-text transition
tables do): after a step that ``terminated``, each further step stays at that
observation with reward 0 and ``terminated=False``; only truncation (``TimeLimit``) or a
reset ends the episode. :class:`CliffFall` makes CliffWalking's fall observable: the step
that would send the agent back to the start enters the cliff cell instead and terminates
(:mod:`ltlrl.models.toytext`). :func:`toytext_env` applies both to a toy-text id, so that
stepping the environment and sampling :func:`~ltlrl.models.toytext.load_toytext`'s
PL-MDP are the same process.
"""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium

from ltlrl.models import toytext


class Absorbing(gymnasium.Wrapper):
    """Terminal states made absorbing (see the module docstring); ``info["absorbed"]``
    is true on the steps that stay."""

    def __init__(self, env: gymnasium.Env):
        super().__init__(env)
        self._end: Any = None
        self._absorbed = False

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._absorbed = False
        return self.env.reset(seed=seed, options=options)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict]:
        if self._absorbed:
            return self._end, 0.0, False, False, {"absorbed": True}
        obs, reward, terminated, truncated, info = self.env.step(action)
        if terminated:
            self._absorbed, self._end = True, obs
        return obs, reward, False, truncated, info


class CliffFall(gymnasium.Wrapper):
    """CliffWalking with falls that enter the cliff cell and terminate."""

    def __init__(self, env: gymnasium.Env):
        super().__init__(env)
        self._obs: Any = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._obs, info = self.env.reset(seed=seed, options=options)
        return self._obs, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        if toytext.is_fall(self.env, float(reward)):
            obs, terminated = toytext.fall_cell(self.env, int(self._obs)), True
        self._obs = obs
        return obs, reward, terminated, truncated, info


def toytext_env(env_id: str, **kwargs: Any) -> gymnasium.Env:
    """The toy-text environment ``env_id`` (``gym:`` prefix optional) with the PL-MDP's
    conventions: cliff falls observable, terminal cells absorbing, and a time limit of
    the PL-MDP's τ where the environment has none."""
    env_id = env_id.removeprefix(toytext.PREFIX)
    env = toytext.make_env(env_id, **kwargs)
    toytext.family_of(env)  # only maps with a built-in labeller
    if env.spec.max_episode_steps is None:  # CliffWalking: the PL-MDP's τ as time limit
        env = toytext.make_env(env_id, **kwargs, max_episode_steps=toytext.horizon(env))
    if toytext.family_of(env) == "CliffWalking":
        env = CliffFall(env)
    return Absorbing(env)
