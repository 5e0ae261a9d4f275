"""``learn``: Q-learning of an LTL task on a PL-MDP (the paper's Algorithm 2), verified.

The learner (:mod:`.kernel`, over the structure in :mod:`.spec`) sees states, labels, its
automaton and rewards; the samples come from a :class:`~.simulator.Simulator`. When the
model is known (``verify=True``, the default) the greedy policy is mapped onto the exact
EP-MDP (:func:`ltlrl.product.build_product`) every ``check_every`` episodes and its exact
satisfaction probability computed (:func:`ltlrl.analysis.policy_probability_product`);
this never feeds back into learning, except that ``target`` may stop the run.

Episodes start at x0 = (s0, l0, q0, F) and run τ steps (MDP actions and ε-actions alike);
an MDP step at an automaton state without an edge for the current label sends the learner
to the absorbing sink: that update uses the sink's value 0 and the **episode ends early**
(``curve_steps`` shows it).

Stop reasons (``LearningResult.stop_reason``):

* ``"converged"``: U(x0) = max_u Q(x0, u) changed by less than ``tolerance`` · U(x0) over
  the last ``window`` episodes (rule in :mod:`.kernel`; never while U(x0) = 0);
* ``"budget"``: ``episodes`` episodes were run;
* ``"verified"``: a checkpoint's exact probability reached ``target`` · Pmax;
* ``"callback"``: the progress callback returned a true value;
* ``"interrupted"``: KeyboardInterrupt (Ctrl-C), caught between kernel calls; the result
  and its state are consistent and can be resumed.

Defaults: the ``"robust"`` recipe (:data:`RECIPES`), because the paper's own settings
cannot keep the promise that ``learn(model)`` gives a policy within 1 % of Pmax:
r_F = 0.9999, γ_F = 1 - 1e-8, Q = 0.5, ε = 0.1, α annealed from 0.1 by 0.9998 per
episode down to 0.001, counterfactual updates, τ from the model file, checkpoints every
50 episodes, stop once a checkpoint's exact probability reaches 0.99 · Pmax (needs the
model; otherwise the budget), budget :data:`DEFAULT_EPISODES` = 50,000 episodes per call.
``**RECIPES["paper"]`` is the paper's Algorithm 2 as published: r_F = 0.99,
γ_F = 0.9999, ε = 1/episode, α = 1/Count(x, u), Q = 0, 2000 episodes, convergence when
U(x0) moved by less than 0.1 % over the last 1000 episodes. (With γ_F = 0.9999 and
α = 1/Count, U(x0) creeps up for tens of thousands of episodes, so an absolute tolerance
over a short window would fire long before anything has converged.)

Why not the paper's settings (``benchmarks/learning.py``, 10 seeds, checkpoints every 10
episodes, cap 20,000 episodes for the paper's, 50,000 for robust; "rew-opt P": exact
satisfaction probability of the exact optimum of the discounted objective,
:func:`ltlrl.analysis.reward_optimal`; episodes median / worst over the seeds that
reached 0.99 · Pmax):

=========  ====  ==========  ============  ==========  ============  ==========  ========
model      Pmax  paper:      paper:        paper + cf  paper + cf    robust:     robust:
                 rew-opt P   reached, ep.  reached     episodes      rew-opt P   episodes
=========  ====  ==========  ============  ==========  ============  ==========  ========
example1   1     1           10/10, 10/10  10/10       10/10         1           10/10
case1      1     1           4/10, 325/730 6/10        170/240       1           55/140
case2      1     1           0/10          0/10        –             1           530/15240
case3      1     **0**       0/10          0/10        –             1           2170/4230
office     1     1           5/10, 60/150  10/10       10/100        1           10/20
=========  ====  ==========  ============  ==========  ============  ==========  ========

ε = 1/episode stops exploring after a few dozen episodes and the greedy policy keeps the
first rewarding route, which on case 2 and case 3 passes cells that may carry Obs (exact
probability 0), on case 1 and office often a suboptimal one. On case 3 no budget can
help: with r_F = 0.99, γ_F = 0.9999 the exact optimum of the discounted objective has
satisfaction probability 0 (it takes a small risk per round); it still has at r_F =
0.999, γ_F = 1 - 1e-7 and is 1 from r_F = 0.9999, γ_F = 1 - 1e-8 on, the robust values.
Counterfactual updates are what make case 2 and case 3 learnable within the budget. The
verified stop picks the first good checkpoint; without a model (``verify=False``) the run
uses its whole budget and the annealed α settles the greedy policy (at 20,000 episodes,
6 seeds: exact probability ≥ 0.99 on every seed of case 1 and case 2, 4 of 6 on case 3).
"""

from __future__ import annotations

import hashlib
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ltlrl.automata.ldgba import LDGBA
from ltlrl.learning.kernel import (
    F_ALPHA,
    F_ALPHA_B,
    F_ALPHA_C,
    F_EPS_A,
    F_EPS_B,
    F_EPS_C,
    F_GAMMA,
    F_RF,
    F_TOL,
    I_ALPHA_KIND,
    I_COUNTERFACTUAL,
    I_EPS_KIND,
    I_L,
    I_QNT,
    I_QT0,
    I_S0,
    I_TAU,
    I_W,
    I_WINDOW,
    converged,
    greedy_rows,
    run_episodes,
)
from ltlrl.learning.rng import seed_state
from ltlrl.learning.schedules import Alpha, Epsilon, as_alpha, as_epsilon
from ltlrl.learning.simulator import Simulator
from ltlrl.learning.spec import LearnerSpec
from ltlrl.learning.state import LearningState
from ltlrl.models.plmdp import PLMDP
from ltlrl.product import EPMDP, EPSILON, build_product

#: Default episode budget (per call of :func:`learn`); the paper recipe's is PAPER_EPISODES.
DEFAULT_EPISODES = 50_000
PAPER_EPISODES = 2000
#: Convergence rule of the paper recipe: |ΔU(x0)| < DEFAULT_TOLERANCE · U(x0) over the
#: last DEFAULT_WINDOW episodes (the default recipe stops on verification instead).
DEFAULT_TOLERANCE = 1e-3
DEFAULT_WINDOW = 1000
#: Default: exact probability of the greedy policy every this many episodes.
DEFAULT_CHECK_EVERY = 50
#: Default stop: the greedy policy's exact probability reached DEFAULT_TARGET · Pmax.
DEFAULT_TARGET = 0.99

STOP_REASONS = ("converged", "budget", "verified", "callback", "interrupted")

#: Named settings: ``learn(model, **RECIPES[name])`` (explicit keywords can be merged on
#: top, ``learn(model, **{**RECIPES[name], "seed": 3})``).
#:
#: * ``"robust"``: :func:`learn`'s defaults, what reaches 0.99 · Pmax on every bundled
#:   example (measurements in the module docstring): r_F = 0.9999, γ_F = 1 - 1e-8 (slow
#:   enough that the exact discounted optimum is a maximum-probability policy on all of
#:   them), a half-optimistic start (Q = 0.5), ε = 0.1, α annealed from 0.1 by 0.9998 per
#:   episode down to 0.001, counterfactual updates, and the verified stop (target 0.99;
#:   needs the model) instead of the convergence rule; budget 50,000 episodes.
#: * ``"paper"``: the paper's Algorithm 2 as published: r_F = 0.99, γ_F = 0.9999,
#:   ε = 1/episode, α = 1/Count, Q = 0, no counterfactual updates, convergence rule,
#:   2000 episodes.
RECIPES: dict[str, dict] = {
    "robust": dict(r_f=0.9999, gamma_f=1 - 1e-8, epsilon=0.1,
                   alpha="exponential:0.1,0.9998,0.001", q_init=0.5, counterfactual=True,
                   target=DEFAULT_TARGET, tolerance=0.0, window=DEFAULT_WINDOW,
                   episodes=DEFAULT_EPISODES),
    "paper": dict(r_f=0.99, gamma_f=0.9999, epsilon="inverse", alpha="inverse", q_init=0.0,
                  counterfactual=False, target=None, tolerance=DEFAULT_TOLERANCE,
                  window=DEFAULT_WINDOW, episodes=PAPER_EPISODES),
}


@dataclass(frozen=True)
class Progress:
    """What :func:`learn` passes to its callback after every kernel call."""

    episode: int           # episodes done (all runs of this state)
    episodes_target: int   # the episode this call runs to at most
    steps: int             # steps done (all runs)
    epsilon: float         # ε of the last episode
    value: float           # U(x0)
    steps_per_second: float  # of this call's kernel time
    seconds: float         # wall time of this call so far
    pmax: float | None
    probability: float | None       # exact probability at the last checkpoint
    best_probability: float | None  # best so far


@dataclass(eq=False)
class LearningResult:
    """The outcome of :func:`learn`.

    ``q`` has shape (num_keys, width): row ``spec.encode(s, li, q, T)``, entries as in
    :mod:`.spec` (unused entries ``q_init``). ``policy[key]`` is the greedy row entry
    (lowest on ties); ``product_policy`` the same policy as global choice indices of
    ``product`` (when verified). ``best_policy`` / ``best_product_policy``: the greedy
    policy at the checkpoint with ``best_probability`` (the final one if that is
    better). Curves are per episode over all episodes of the state (resumed runs
    included); ``check_*`` the exact-probability checkpoints.
    """

    spec: LearnerSpec
    state: LearningState
    q: np.ndarray
    counts: np.ndarray
    policy: np.ndarray
    value: float                 # U(x0) = max_u Q(x0, u), the estimated probability
    stop_reason: str
    episodes: int                # total (all runs of the state)
    steps: int
    episodes_run: int            # in this call
    steps_run: int
    seconds: float               # wall time of this call
    kernel_seconds: float        # time inside the kernel in this call
    compile_seconds: float       # numba compilation / cache load in this call
    steps_per_second: float      # steps_run / kernel_seconds
    pmax: float | None = None
    policy_probability: float | None = None  # exact, of the final greedy policy
    best_probability: float | None = None    # best checkpoint so far
    best_episode: int | None = None
    product: EPMDP | None = field(default=None, repr=False)
    product_policy: np.ndarray | None = field(default=None, repr=False)
    best_policy: np.ndarray | None = field(default=None, repr=False)  # rows, per key
    best_product_policy: np.ndarray | None = field(default=None, repr=False)

    @property
    def estimated_probability(self) -> float:
        return self.value

    @property
    def curve_value(self) -> np.ndarray:
        """U(x0) after each episode."""
        return self.state.curve("value")

    @property
    def curve_reward(self) -> np.ndarray:
        """Reward collected in each episode (undiscounted sum of R)."""
        return self.state.curve("reward")

    @property
    def curve_accepting(self) -> np.ndarray:
        """Accepting steps in each episode."""
        return self.state.curve("accepting")

    @property
    def curve_steps(self) -> np.ndarray:
        """Steps of each episode (τ, or fewer when the learner fell into the sink)."""
        return self.state.curve("steps")

    @property
    def check_episode(self) -> np.ndarray:
        return self.state.check_episode

    @property
    def check_steps(self) -> np.ndarray:
        return self.state.check_steps

    @property
    def check_probability(self) -> np.ndarray:
        return self.state.check_probability

    def q_values(self, s: int, label: int, q: int, T: int | None = None) -> np.ndarray:
        """Q of the enabled entries at (s, label bitmask, q, T); T defaults to F."""
        spec = self.spec
        T = spec.full_frontier if T is None else T
        key = int(spec.encode(s, spec.label_index(label), q, T))
        a, j = spec.num_actions(s, q)
        return self.q[key, :a + j].copy()

    def action(self, s: int, label: int, q: int, T: int | None = None) -> str:
        """Name of the greedy action at (s, label bitmask, q, T)."""
        spec = self.spec
        T = spec.full_frontier if T is None else T
        key = int(spec.encode(s, spec.label_index(label), q, T))
        return spec.action_name(s, q, int(self.policy[key]))

    def save(self, path: str | os.PathLike[str]):
        """Save the learning state (for ``learn(..., resume=path)``)."""
        return self.state.save(path)

    def summary(self) -> dict:
        """JSON-ready numbers (the ``ltlrl learn --json`` fields and more)."""
        return {
            "estimated_probability": self.value, "policy_probability": self.policy_probability,
            "pmax": self.pmax, "best_probability": self.best_probability,
            "best_episode": self.best_episode, "stop_reason": self.stop_reason,
            "episodes": self.episodes, "steps": self.steps,
            "episodes_run": self.episodes_run, "steps_run": self.steps_run,
            "steps_per_second": self.steps_per_second, "seconds": self.seconds,
            "kernel_seconds": self.kernel_seconds, "compile_seconds": self.compile_seconds,
            "product_states": None if self.product is None else self.product.num_states,
            "q_table_rows": int(self.q.shape[0]), "q_table_width": int(self.q.shape[1]),
        }


# -- helpers ------------------------------------------------------------------------------
def _automaton(task) -> LDGBA:
    from ltlrl.analysis.tasks import task_automaton

    return task_automaton(task)


def _task_id(task, aut: LDGBA) -> str:
    if isinstance(task, str):
        return task
    if aut.formula is not None and not isinstance(task, LDGBA):
        return str(aut.formula)
    return "hoa-sha1:" + hashlib.sha1(aut.to_hoa().encode()).hexdigest()


def row_widths(spec: LearnerSpec) -> np.ndarray:
    """A(s) + J(q) of every key."""
    s, _, q, _ = spec.decode(np.arange(spec.num_keys, dtype=np.int64))
    return (np.diff(spec.choice_ptr)[s] + np.diff(spec.jump_ptr)[q]).astype(np.int64)


class ProductMap:
    """Maps learner keys onto the product states of an exact EP-MDP (same model structure
    and automaton): ``keys[x]`` the key of product state x (-1 for the sink). Checks once
    that every product state's choices are its key's row entries, in order."""

    def __init__(self, spec: LearnerSpec, product: EPMDP):
        real = product.state_s >= 0
        s = product.state_s.astype(np.int64)
        li = np.searchsorted(spec.labels, product.state_label)
        li = np.minimum(li, len(spec.labels) - 1)
        if (real & (spec.labels[li] != product.state_label)).any():
            raise ValueError("the product has labels the learner does not know")
        keys = np.where(real, spec.encode(np.maximum(s, 0), li, np.maximum(product.state_q, 0),
                                          product.state_T), -1)
        nA = np.diff(spec.choice_ptr)
        nJ = np.diff(spec.jump_ptr)
        width = np.diff(product.choice_ptr)
        sq = np.maximum(product.state_q, 0)
        sr = np.maximum(s, 0)
        if (real & (width != nA[sr] + nJ[sq])).any():
            raise ValueError("product choices do not match the learner's rows")
        owner = product.choice_state()
        local = np.arange(product.num_choices) - product.choice_ptr[owner]
        cr = real[owner]
        so, qo = sr[owner], sq[owner]
        mdp = local < nA[so]
        ok_mdp = product.choice_action == spec.choice_action[
            np.minimum(spec.choice_ptr[so] + local, len(spec.choice_action) - 1)]
        jidx = np.clip(spec.jump_ptr[qo] + local - nA[so], 0, max(len(spec.jump_to) - 1, 0))
        jt = spec.jump_to[jidx] if len(spec.jump_to) else np.zeros_like(jidx)
        ok_jump = (product.choice_action == EPSILON) & (product.choice_jump == jt)
        if (cr & ~np.where(mdp, ok_mdp, ok_jump)).any():
            raise ValueError("product choices are not in the learner's row order")
        self.product = product
        self.keys = keys
        self.real = real

    def policy(self, greedy: np.ndarray) -> np.ndarray:
        """Global choice indices of the product from greedy row entries per key."""
        local = np.where(self.real, greedy[np.maximum(self.keys, 0)], 0)
        return self.product.choice_ptr[:-1] + local


def _resolve_state(resume) -> LearningState | None:
    if resume is None:
        return None
    if isinstance(resume, LearningState):
        return resume.copy()
    if isinstance(resume, LearningResult):
        return resume.state.copy()
    return LearningState.load(resume)


# -- the entry point ----------------------------------------------------------------------
def learn(model: PLMDP, task=None, *, episodes: int | None = None, steps: int | None = None,
          seed: int = 0, r_f: float = 0.9999, gamma_f: float = 1 - 1e-8,
          epsilon: Epsilon | str | float = 0.1,
          alpha: Alpha | str | float = "exponential:0.1,0.9998,0.001",
          q_init: float = 0.5, counterfactual: bool = True, frontier: bool = True,
          check_every: int | None = DEFAULT_CHECK_EVERY, verify: bool = True,
          target: float | None = DEFAULT_TARGET, tolerance: float = 0.0,
          window: int = DEFAULT_WINDOW, chunk: int | None = None,
          callback: Callable[[Progress], object] | None = None,
          resume: LearningState | LearningResult | str | os.PathLike[str] | None = None,
          simulator: Simulator | None = None) -> LearningResult:
    """Learn a policy for ``task`` on ``model`` by Q-learning over the EP-MDP.

    Parameters
    ----------
    model: the PL-MDP. The learner reads only its structure (states, enabled actions,
        labels that occur, initial state); samples come from ``simulator`` (default
        ``Simulator(model)``, which must share that structure).
    task: LTL text, a ``Formula`` or an ``LDGBA``; default ``model.task``.
    episodes: episode budget of this call (default :data:`DEFAULT_EPISODES`); on resume,
        further episodes.
    steps: episode length τ (default ``model.horizon``).
    seed: seeds the generator (xoshiro256**) of a fresh run; ignored on resume (the
        saved generator state continues).
    r_f, gamma_f: reward/discount of accepting and other steps (paper's eqs. 6-7).
    epsilon, alpha: schedules (:mod:`.schedules`): default ε = 1/episode, α = 1/Count.
    q_init: initial value of every Q entry (the paper: 0; e.g. 1, an upper bound of all
        values, makes the greedy choice try every action once: optimistic start).
    counterfactual: replay each MDP transition for every reachable (q, T) (:mod:`.kernel`).
    frontier: learn on the E-LDGBA product (default) or the plain product (no frontier).
    check_every: exact probability of the greedy policy every this many episodes (and
        at the end); None or 0: only at the end. Needs ``verify``.
    verify: compute Pmax and exact policy probabilities (the model is known).
    target: stop (reason "verified") once a checkpoint reaches ``target`` · Pmax - 1e-9
        (e.g. 0.99); None: never.
    tolerance, window: convergence rule on U(x0) (:mod:`.kernel`); tolerance <= 0 turns
        it off.
    chunk: episodes per kernel call (default: adaptive, about 0.1 s per call). Results do
        not depend on it.
    callback: called with a :class:`Progress` after every kernel call; a true return
        value stops the run (reason "callback").
    resume: a :class:`LearningState`, a :class:`LearningResult` or a saved state's path
        to continue (the learning settings must agree; ValueError otherwise).
    simulator: a custom :class:`Simulator` (e.g. of another model with the same
        structure); exact checks then use ``simulator.model``.
    """
    t_start = time.perf_counter()
    if task is None:
        task = model.task
        if task is None:
            raise ValueError(f"model {model.name!r} records no task; pass task=...")
    tau = int(steps if steps is not None else (model.horizon or 0))
    if tau < 1:
        raise ValueError("the episode length τ (steps) must be a positive integer; "
                         "the model records no horizon")
    budget = DEFAULT_EPISODES if episodes is None else int(episodes)
    if budget < 0:
        raise ValueError("episodes must be >= 0")
    if not (0.0 < r_f < 1.0 and 0.0 < gamma_f <= 1.0):
        raise ValueError("need 0 < r_F < 1 and 0 < γ_F <= 1")
    if window < 1:
        raise ValueError("window must be >= 1")
    eps = as_epsilon(epsilon)
    alp = as_alpha(alpha)
    aut = _automaton(task)
    spec = LearnerSpec.build(model, aut, frontier=frontier)
    sim = simulator if simulator is not None else Simulator(model, spec.labels)
    if (sim.num_states != spec.num_states
            or not np.array_equal(sim.model.choice_ptr, spec.choice_ptr)
            or not np.array_equal(sim.labels, spec.labels)
            or sim.model.initial != spec.initial_state):
        raise ValueError("the simulator's model does not have the learner's structure")

    W = spec.width
    L = spec.num_labels
    NT = spec.num_frontiers
    settings = {
        "r_f": float(r_f), "gamma_f": float(gamma_f), "tau": tau,
        "epsilon": eps.describe(), "alpha": alp.describe(),
        "counterfactual": bool(counterfactual), "frontier": bool(frontier),
        "q_init": float(q_init),
        "num_keys": spec.num_keys, "width": W, "labels": [int(x) for x in spec.labels],
        "num_states": spec.num_states, "task": _task_id(task, aut), "seed": int(seed),
        "model": model.name,
    }
    state = _resolve_state(resume)
    if state is None:
        state = LearningState.fresh(spec.num_keys * W, L, seed_state(seed), settings)
        state.q[:] = q_init
    else:
        bad = state.mismatches(settings)
        if bad:
            raise ValueError("cannot resume with different learning settings: "
                             + "; ".join(bad))
    eps_kind, ea, eb, ec = eps.code()
    alpha_kind, aa, ab, ac = alp.code()
    fpar = np.zeros(9)
    fpar[F_RF], fpar[F_GAMMA] = r_f, gamma_f
    fpar[F_EPS_A], fpar[F_EPS_B], fpar[F_EPS_C] = ea, eb, ec
    fpar[F_ALPHA], fpar[F_ALPHA_B], fpar[F_ALPHA_C], fpar[F_TOL] = aa, ab, ac, tolerance
    ipar = np.zeros(10, dtype=np.int64)
    ipar[I_TAU], ipar[I_EPS_KIND], ipar[I_ALPHA_KIND] = tau, eps_kind, alpha_kind
    ipar[I_COUNTERFACTUAL], ipar[I_WINDOW] = int(bool(counterfactual)), window
    ipar[I_L], ipar[I_QNT], ipar[I_W] = L, spec.num_q * NT, W
    ipar[I_S0], ipar[I_QT0] = spec.initial_state, spec.initial_qt
    structure = spec.kernel_arrays()

    # Exact analysis (the model is known).
    pmap = pmax = None
    if verify:
        from ltlrl.analysis import max_probability_product

        product = build_product(sim.model, aut, frontier=frontier)
        pmax = max_probability_product(product).pmax
        pmap = ProductMap(spec, product)
    widths = row_widths(spec)
    every = int(check_every or 0) if verify else 0

    def greedy_policy() -> np.ndarray:
        return greedy_rows(state.q.reshape(-1, W), widths)

    def exact(policy_rows: np.ndarray) -> float:
        from ltlrl.analysis import policy_probability_product

        return policy_probability_product(pmap.product, pmap.policy(policy_rows))

    def best() -> tuple[float | None, int | None]:
        if not len(state.check_probability):
            return None, None
        i = int(np.argmax(state.check_probability))
        return float(state.check_probability[i]), int(state.check_episode[i])

    def verified() -> bool:
        return (target is not None and pmax is not None and len(state.check_probability) > 0
                and state.check_probability[-1] >= target * pmax - 1e-9)

    def kernel_call(stop_episode: int) -> int:
        return run_episodes(sim.data, *structure, state.q, state.counts, state.init_count,
                            state.rng, fpar, ipar, state.progress, state.curve_value,
                            state.curve_reward, state.curve_accepting, state.curve_steps,
                            stop_episode)

    start_episode, start_steps = state.episodes, state.steps
    end_episode = start_episode + budget
    state.reserve(end_episode)
    t0 = time.perf_counter()
    kernel_call(start_episode)  # compiles or loads from numba's cache; runs no episode
    compile_seconds = time.perf_counter() - t0

    kernel_seconds = 0.0
    reason = None
    if converged(state.curve_value, state.episodes, tolerance, window):
        reason = "converged"
    elif verified():
        reason = "verified"
    size = chunk if chunk else 10
    try:
        while reason is None:
            if state.episodes >= end_episode:
                reason = "budget"
                break
            stop = min(end_episode, state.episodes + max(1, int(size)))
            if every:
                stop = min(stop, (state.episodes // every + 1) * every)
            t0 = time.perf_counter()
            ran = kernel_call(stop)
            dt = time.perf_counter() - t0
            kernel_seconds += dt
            state.kernel_seconds += dt
            if not chunk and ran:
                size = int(min(100_000, max(1, ran * 0.1 / max(dt, 1e-6))))
            if state.progress[2]:
                reason = "converged"
            if every and state.episodes % every == 0 and (
                    not len(state.check_episode) or state.check_episode[-1] != state.episodes):
                rows = greedy_policy()
                state.add_checkpoint(exact(rows), rows)
                if reason is None and verified():
                    reason = "verified"
            if callback is not None:
                b, _ = best()
                run_steps = state.steps - start_steps
                prog = Progress(
                    episode=state.episodes, episodes_target=end_episode, steps=state.steps,
                    epsilon=eps.value(max(state.episodes, 1)),
                    value=float(state.curve_value[state.episodes - 1]) if state.episodes else 0.0,
                    steps_per_second=run_steps / kernel_seconds if kernel_seconds > 0 else 0.0,
                    seconds=time.perf_counter() - t_start, pmax=pmax,
                    probability=(float(state.check_probability[-1])
                                 if len(state.check_probability) else None),
                    best_probability=b)
                if callback(prog) and reason is None:
                    reason = "callback"
    except KeyboardInterrupt:
        reason = "interrupted"
    state.stop_reason = reason

    policy = greedy_policy()
    final_p = product_policy = None
    if pmap is not None:
        product_policy = pmap.policy(policy)
        if len(state.check_episode) and state.check_episode[-1] == state.episodes:
            final_p = float(state.check_probability[-1])
        else:
            try:
                final_p = exact(policy)
            except KeyboardInterrupt:
                final_p = None
    b, be = best()
    best_rows = state.best_policy if len(state.best_policy) else None
    if final_p is not None and (b is None or final_p > b):
        b, be, best_rows = final_p, state.episodes, policy
    steps_run = state.steps - start_steps
    u0 = float(state.curve_value[state.episodes - 1]) if state.episodes else 0.0
    return LearningResult(
        spec=spec, state=state, q=state.q.reshape(-1, W), counts=state.counts.reshape(-1, W),
        policy=policy, value=u0, stop_reason=reason, episodes=state.episodes,
        steps=state.steps, episodes_run=state.episodes - start_episode, steps_run=steps_run,
        seconds=time.perf_counter() - t_start, kernel_seconds=kernel_seconds,
        compile_seconds=compile_seconds,
        steps_per_second=steps_run / kernel_seconds if kernel_seconds > 0 else 0.0,
        pmax=pmax, policy_probability=final_p, best_probability=b, best_episode=be,
        product=None if pmap is None else pmap.product, product_policy=product_policy,
        best_policy=best_rows,
        best_product_policy=None if pmap is None or best_rows is None else pmap.policy(best_rows))
