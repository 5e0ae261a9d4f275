"""Q-learning of LTL tasks over the EP-MDP (the paper's Algorithm 2), in numba kernels.

* :func:`learn` – the entry point: learn, verify against the exact model, report
  (:class:`LearningResult`); checkpoints (:class:`LearningState`) resume bit for bit.
* :class:`Simulator` – samples s' ~ p_S and l' ~ p_L; the only reader of probabilities.
* :class:`LearnerSpec` – what the learner knows: MDP structure, its automaton, the keys
  (s, l, q, T) of its dense Q-table.
* :class:`Epsilon`, :class:`Alpha` – named exploration and learning-rate schedules.
* :mod:`.kernel` – the numba kernel :func:`~.kernel.run_episodes`.
* :data:`RECIPES` – named settings ("paper": the defaults; "robust": verified learning).

Stepping by hand (e.g. an environment): ``sim = Simulator(model, spec.labels)``,
``rs = Simulator.rng(seed)``; ``s, li = sim.reset(rs)``, ``q, T = spec.q0,
spec.full_frontier``; an MDP action u < A(s) is the global choice
``spec.choice_ptr[s] + u``: ``spec.automaton_step(q, T, li)`` gives (q', T', accepting)
or None (the sink), then ``s, li = sim.step(choice, rs)``; an ε-action u >= A(s) jumps
to ``spec.jump_to[spec.jump_ptr[q] + u - A(s)]``. Rewards: 1 - r_F on accepting steps.
"""

from ltlrl.learning.api import (
    DEFAULT_CHECK_EVERY,
    DEFAULT_EPISODES,
    DEFAULT_TOLERANCE,
    DEFAULT_WINDOW,
    RECIPES,
    STOP_REASONS,
    LearningResult,
    ProductMap,
    Progress,
    learn,
)
from ltlrl.learning.schedules import Alpha, Epsilon, as_alpha, as_epsilon
from ltlrl.learning.simulator import Simulator
from ltlrl.learning.spec import LearnerSpec
from ltlrl.learning.state import LearningState

__all__ = [
    "DEFAULT_CHECK_EVERY", "DEFAULT_EPISODES", "DEFAULT_TOLERANCE", "DEFAULT_WINDOW",
    "RECIPES", "STOP_REASONS", "Alpha", "Epsilon", "LearnerSpec", "LearningResult", "LearningState",
    "ProductMap", "Progress", "Simulator", "as_alpha", "as_epsilon", "learn",
]
