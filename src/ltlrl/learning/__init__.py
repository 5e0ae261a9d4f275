"""Learning LTL tasks over the EP-MDP from samples: learners, one shared loop, settings.

The way in is ``ltlrl.learn`` (:mod:`ltlrl.pipeline`), one floor up: it injects what
this layer must not import (the exact analysis, as planner and scorer).

* :mod:`.source` – :class:`Source`, where samples come from (:class:`ModelSource`: a
  PL-MDP's tables; ``ltlrl.envs.EnvSource``: an environment's ``step``), and
  :func:`episode_length`, the rule for τ.
* :func:`run_learner` – the learner for a settings object on a structure and a simulator.
* :mod:`.settings` – typed settings objects (:class:`QLearning`) and :data:`RECIPES`;
  the command-line flags are derived from them.
* :mod:`.loop` – :func:`train`, the loop every learner shares (checkpoints, stops,
  Ctrl-C, resume), and the :class:`Learner` / :class:`Verifier` interfaces.
* :mod:`.qlearning` – :class:`QLearner`, the paper's Algorithm 2 and its variants, over
  the numba kernel :mod:`.kernel`.
* :mod:`.model_based` – :class:`ModelBasedLearner` (settings :class:`ModelBased`, recipe
  ``"model-based"``): directed exploration, then a plan on its own estimate by an
  injected planner (``ltlrl.learn(..., plan=...)``).
* :mod:`.bounded` – :class:`BoundedLearner` (settings :class:`Bounded`, recipe
  ``"bounded"``, the default): samples where the bounds on the product's values are
  apart, anytime-valid bounds from an injected engine (``ltlrl.learn(..., bound=...)``).
* :class:`Simulator` – samples s' ~ p_S and l' ~ p_L; the only reader of probabilities.
* :class:`LearnerSpec` – what the learner knows: MDP structure, its embedded automaton
  (:mod:`ltlrl.embedded`), the keys (s, l, q, T) of its dense Q-table.
* :class:`LearningState` – everything a run needs to continue bit for bit.
* :class:`Samples` – the draws a model-learning learner has recorded (what a certificate
  reads: :mod:`ltlrl.certificate`).
* :mod:`.run_dir` – a run directory (``ltlrl learn --out``) written and read back.

Stepping by hand (e.g. an environment): ``sim = Simulator(model, spec.labels)``,
``rs = Simulator.rng(seed)``; ``s, li = sim.reset(rs)``, ``q, T = spec.q0,
spec.full_frontier``; an MDP action u < A(s) is the global choice
``spec.choice_ptr[s] + u``: ``spec.automaton_step(q, T, li)`` gives (q', T', accepting)
or None (the sink), then ``s, li = sim.step(choice, rs)``; an ε-action u >= A(s) jumps
to ``spec.jump_to[spec.jump_ptr[q] + u - A(s)]``.
"""

import importlib
from typing import Any

#: Public name -> the submodule that defines it, imported on first use (PEP 562), so
#: that reading the settings (e.g. for the command line's flags) does not load numba.
_EXPORTS = {
    "LEARNERS": "api",
    "run_learner": "api",
    "STOP_REASONS": "loop",
    "Learner": "loop",
    "Progress": "loop",
    "Verifier": "loop",
    "train": "loop",
    "BoundedLearner": "bounded",
    "ModelBasedLearner": "model_based",
    "Planner": "model_based",
    "QLearner": "qlearning",
    "LearningResult": "result",
    "Samples": "samples",
    "Alpha": "schedules",
    "Epsilon": "schedules",
    "as_alpha": "schedules",
    "as_epsilon": "schedules",
    "DEFAULT_RECIPE": "settings",
    "DEFAULT_SEED": "settings",
    "RECIPES": "settings",
    "Bounded": "settings",
    "Loop": "settings",
    "ModelBased": "settings",
    "QLearning": "settings",
    "resolve": "settings",
    "Simulator": "simulator",
    "ModelSource": "source",
    "Source": "source",
    "episode_length": "source",
    "LearnerSpec": "spec",
    "LearningState": "state",
}

__all__ = [
    "DEFAULT_RECIPE",
    "DEFAULT_SEED",
    "LEARNERS",
    "RECIPES",
    "STOP_REASONS",
    "Alpha",
    "Bounded",
    "BoundedLearner",
    "Epsilon",
    "Learner",
    "LearnerSpec",
    "LearningResult",
    "LearningState",
    "Loop",
    "ModelBased",
    "ModelBasedLearner",
    "ModelSource",
    "Planner",
    "Progress",
    "QLearner",
    "QLearning",
    "Samples",
    "Simulator",
    "Source",
    "Verifier",
    "as_alpha",
    "as_epsilon",
    "episode_length",
    "resolve",
    "run_learner",
    "train",
]


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        hint = ": the way in is ltlrl.learn" if name == "learn" else ""
        raise AttributeError(f"module 'ltlrl.learning' has no attribute {name!r}{hint}")
    value = getattr(importlib.import_module(f"ltlrl.learning.{_EXPORTS[name]}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
