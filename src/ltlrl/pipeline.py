"""``ltlrl.learn``: the one way in, for every learner and every source of samples.

The learning pipeline is wired here and nowhere else: the recipe is resolved
(:func:`ltlrl.learning.settings.resolve`), the task's automaton built, the source of
samples (:class:`~ltlrl.learning.source.Source`: a PL-MDP, a Gymnasium environment) asked
once for the learner's structure, its simulator and its identity, τ computed once
(:func:`~ltlrl.learning.source.episode_length`), the model-based learner given its
planner and certifier and the bounded learner its engine, the exact scorer given when
the source knows its model and ``verify`` is on, and the certificate of either learner
(from its own samples) added to the result. The learning layer (:mod:`ltlrl.learning`)
never imports the exact analysis; this module, one floor up, injects it.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable
from typing import Any

from ltlrl.automata import task_automaton
from ltlrl.errors import TaskError
from ltlrl.fingerprint import automaton_fingerprint, task_id
from ltlrl.interval_bounds import interval_bounds
from ltlrl.learning.api import run_learner
from ltlrl.learning.bounded import Engine, certificate_summary
from ltlrl.learning.loop import Progress
from ltlrl.learning.model_based import Certifier, Planner
from ltlrl.learning.result import LearningResult
from ltlrl.learning.rng import check_seed
from ltlrl.learning.settings import DEFAULT_SEED, Bounded, Loop, ModelBased, resolve
from ltlrl.learning.source import ModelSource, Source, episode_length
from ltlrl.learning.spec import LearnerSpec
from ltlrl.learning.state import LearningState
from ltlrl.models.errors import ModelError
from ltlrl.models.plmdp import PLMDP
from ltlrl.verify import ExactVerifier, certify_learned, certify_plan, exact_plan


def as_source(source: Any) -> Source:
    """``source`` as a :class:`~ltlrl.learning.source.Source`: a PL-MDP is a
    :class:`~ltlrl.learning.source.ModelSource`, a Gymnasium environment an
    :class:`~ltlrl.envs.EnvSource` with its built-in labeller (toy-text maps); a source
    stays as it is."""
    if isinstance(source, PLMDP):
        return ModelSource(source)
    if isinstance(source, Source):
        return source
    if hasattr(source, "step") and hasattr(source, "action_space"):
        from ltlrl.envs.blackbox import EnvSource

        return EnvSource(source)
    raise TypeError(
        f"cannot learn from a {type(source).__name__}: give a PL-MDP (ltlrl.load_model), "
        "a Gymnasium environment or an ltlrl.envs.EnvSource"
    )


def learn(
    source: Source | PLMDP | Any,
    task: Any = None,
    recipe: Loop | str | None = None,
    *,
    seed: int = DEFAULT_SEED,
    verify: bool = True,
    resume: LearningState | LearningResult | str | os.PathLike[str] | None = None,
    chunk: int | None = None,
    callback: Callable[[Progress], object] | None = None,
    plan: Planner = exact_plan,
    certify: Certifier | None = certify_plan,
    bound: Engine = interval_bounds,
    **overrides: Any,
) -> LearningResult:
    """Learn a policy for ``task`` from the samples of ``source``.

    Parameters
    ----------
    source: a PL-MDP (``ltlrl.load_model``; the learner reads only its structure and
        samples its tables), a Gymnasium environment with a built-in labeller (a
        toy-text map), or any :class:`~ltlrl.learning.source.Source`, e.g.
        :class:`~ltlrl.envs.EnvSource` (an environment with your labeller) or
        :class:`~ltlrl.learning.source.ModelSource` (a model with another model's
        samples).
    task: LTL text, a ``Formula`` or an ``LDGBA``; default the task the source records.
    recipe: a settings object (:class:`~ltlrl.learning.settings.QLearning`,
        :class:`~ltlrl.learning.settings.ModelBased`), a recipe's name
        (:data:`~ltlrl.learning.settings.RECIPES`), or None for the default recipe
        (:data:`~ltlrl.learning.settings.DEFAULT_RECIPE`, ``"bounded"``);
        ``overrides`` (field names, e.g. ``episodes=5000, r_f=0.99``) change fields of
        it. ``episodes`` is the budget of this call: on resume, ``episodes=N`` runs N
        further episodes, and without it the run finishes its own recorded budget.
    seed: seeds the learner's generator (xoshiro256**) and the environment's first
        reset of a fresh run; ignored on resume (the saved generators continue).
    verify: score the learner's greedy policies exactly on the source's exact model
        (``source.exact``: a PL-MDP's own, or the one given to an environment source),
        when it has one: Pmax and the policy's probability at checkpoints, and the
        ``target`` stop. ``verify=False``: the source is a simulator only, and nothing
        reads a probability (the stop rule and the returned policy included).
    resume: a :class:`~ltlrl.learning.LearningState`, a :class:`LearningResult` or a
        saved state's path to continue (the settings and the source must agree;
        :class:`~ltlrl.errors.CheckpointError` otherwise).
    chunk: episodes per learner call (default adaptive, about 0.1 s). Results do not
        depend on it.
    callback: called with a :class:`~ltlrl.learning.Progress` after every chunk; a true
        return value stops the run (reason "callback").
    plan: the model-based learner's planner (:data:`~ltlrl.learning.model_based.
        Planner`; default the exact analysis of its own estimate,
        :func:`ltlrl.verify.exact_plan`, which reads nothing of the true model).
    certify: the certifier of its rounds (default :func:`ltlrl.verify.certify_plan`,
        from its own samples; None: no certificate rounds).
    bound: the bounded learner's engine (:data:`~ltlrl.learning.bounded.Engine`;
        default :func:`ltlrl.interval_bounds.interval_bounds`, which reads only its
        interval model of the samples).
    """
    seed = check_seed(seed)
    cfg = resolve(recipe, **overrides)
    src = as_source(source)
    if task is None:
        task = src.task
        if task is None:
            raise TaskError(f"{src.name!r} records no task; pass task=...")
    aut = task_automaton(task)
    src.check_task(aut)
    tau = episode_length(cfg, src)
    spec, sim = src.open(aut, frontier=cfg.frontier, seed=seed)
    identity = {
        "task": task_id(task, aut),
        "seed": seed,
        "model": src.name,
        **src.fingerprint(),
        "automaton_hash": automaton_fingerprint(aut),
        "simulator": src.kind,
    }
    result = run_learner(
        spec,
        sim,
        cfg,
        tau,
        identity,
        resume=resume,
        verify=_scorer(src) if verify else None,
        chunk=chunk,
        callback=callback,
        plan=plan,
        certify=certify,
        bound=bound,
        episodes_given="episodes" in overrides,
    )
    return _certified(dataclasses.replace(result, simulator=sim))


def _scorer(source: Source) -> Callable[[LearnerSpec], ExactVerifier] | None:
    """The exact scorer of a learner's greedy policies on ``source``'s exact model (None
    when it has none)."""
    exact = source.exact
    if exact is None:
        return None

    def make(spec: LearnerSpec) -> ExactVerifier:
        verifier = ExactVerifier(exact, spec)
        if not spec.fits(verifier.product):
            raise ModelError(
                f"model {exact.name!r} does not have the structure of {source.name} "
                "(states, actions, labels): it cannot score the learned policy"
            )
        return verifier

    return make


def _certified(result: LearningResult) -> LearningResult:
    """``result`` with its learner's certificate from its own samples: the bounded
    learner's bounds as its last check left them
    (:func:`~ltlrl.learning.bounded.certificate_summary`), or the model-based learner's
    (:func:`ltlrl.verify.certify_learned`) unless interrupted (a Ctrl-C during the
    certificate makes the run an interrupted one: its state is whole, and a resume
    certifies it)."""
    if isinstance(result.settings, Bounded):
        return result.replace(certificate=certificate_summary(result.state, result.settings))
    if not isinstance(result.settings, ModelBased) or result.stop_reason == "interrupted":
        return result
    from ltlrl.learning.model_based import record_certificate

    try:
        certificate = certify_learned(result).summary()
    except KeyboardInterrupt:
        result.state.stop_reason = "interrupted"
        return dataclasses.replace(result, stop_reason="interrupted")
    record_certificate(result.state, certificate["lower_bound"], certificate["upper_bound"])
    spec = result.spec  # the draws per choice its certificate vouches for a support from
    certificate["n_star"] = result.settings.top_up_samples(len(spec.choice_action), spec.num_states)
    return dataclasses.replace(result, certificate=certificate)
