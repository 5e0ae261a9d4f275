"""The model-based learner: directed exploration, then an exact plan on its own estimate.

Read top to bottom. The learner records, per MDP choice c = (s, a), samples of its
outcome (s', l') while it has fewer than mreq[c] (mreq[c] = m at first): their number
N[c] (the state's ``counts``) and their multiset (at most ``max_outcomes`` distinct
ones). c is *unknown* while N[c] < mreq[c]; a known choice's table holds exactly its
first mreq[c] recorded draws (what :mod:`ltlrl.certificate` needs).

1. **Explore** (:func:`.model_based_kernel.explore_episodes`): episodes of at most τ
   steps from s0 through the simulator, on the MDP alone, greedy on the count-optimistic
   exploration table X over choices (the state's ``q``: an unknown choice is worth 1, a
   known one γ_x times the expected V of its observed outcomes; Gauss–Seidel sweeps
   after a choice becomes known, a backup of every choice taken). An episode ends early
   in a state from which no unknown choice can be reached in the graph of observed
   outcomes; the phase ends when that is so at s0 (or with the step budget spent).
2. **Plan**: the estimated PL-MDP (:func:`estimate_model`: p̂(s'|c) from c's outcomes
   pooled over labels, p̂(l|s') from every label seen on entering s' — and at s0 the
   initial labels —, a never-tried choice a self-loop) goes to the injected planner
   ``plan(estimate, spec) -> (rows, values, value)``; ``value`` is the estimate's Pmax
   U(x0). The learner cannot compute it itself (the exact analysis is not part of this
   layer); :func:`ltlrl.verify.exact_plan` is the planner ``ltlrl.learn`` passes.
3. **Escalate** (once): if U(x0) < 1 - 1e-9, mreq[c] = max(mreq[c], m2) everywhere and
   back to 1.
4. **Top up**: every choice of the states the plan passes from x0 in the estimate
   (:func:`~.model_based_kernel.plan_choices`; ``top_up="choices"``: the plan's choices
   only) with fewer than m2 samples gets mreq = m2, back to 1. Once none is short: if a
   state the plan reaches has had its label drawn fewer times than a certificate needs
   (:meth:`~.settings.ModelBased.label_samples`), the choices below m2 seen leading
   into it get mreq = m2, back to 1.
5. **Certify** (with an injected certifier and ``gap``): certificate round r bounds the
   plan's probability from below and Pmax from above at confidence δ
   (:mod:`ltlrl.certificate`; its good event is fixed before any sample is drawn, so it
   covers every round at once); unless the bounds are within ``gap``, the lower bound
   reached ``certify_target``, ``cert_rounds`` rounds are done or the step budget has no
   room for twice the draws, the choices of the plan's states get mreq = m2 · 2^(r+1),
   back to 1.

When nothing is short (or after ``max_rounds`` plans, or with the step budget spent)
the learner is done (``converged``) and its policy is the last plan. m2 defaults to the
samples the first certificate needs to vouch for a support
(:meth:`~.settings.ModelBased.top_up_samples`).

Everything that continues a run (X as the state's ``q``, N as its ``counts``, the
generator, the sample tables, mreq, the live states, phase counters, the last plan) lives
in the :class:`~.state.LearningState` (its own arrays typed as :class:`ModelBasedTables`),
so a run resumes bit for bit. Its draws, as a certificate reads them, are
:meth:`ModelBasedLearner.samples` (:class:`~.samples.Samples`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ltlrl.learning.model_based_kernel import (
    PH_CHANGED,
    PH_DONE,
    PH_ESCALATED,
    PH_FINISHED,
    PH_IDLE,
    PH_ROUNDS,
    PH_SIZE,
    ExploreSettings,
    ExploreTables,
    explore_episodes,
    plan_choices,
)
from ltlrl.learning.rng import seed_state
from ltlrl.learning.samples import Samples, estimate_model, label_counts
from ltlrl.learning.settings import DEFAULT_SEED, ModelBased, learning_fields
from ltlrl.learning.simulator import Simulator
from ltlrl.learning.spec import LearnerSpec
from ltlrl.learning.state import P_CONVERGED, P_STEPS, LearningState
from ltlrl.models.plmdp import PLMDP

#: The planner's contract: ``plan(estimate, spec) -> (rows, values, value)``: ``rows`` a
#: row entry (int) for every key of ``spec`` (the optimal memoryless strategy of the
#: estimate's EP-MDP; any entry where the estimate's product does not reach), ``values``
#: the estimate's optimal probability per key (0 where not reached), ``value`` the
#: estimate's Pmax from x0.
Planner = Callable[[PLMDP, LearnerSpec], tuple[np.ndarray, np.ndarray, float]]

#: The certifier's contract: ``certify(spec, samples, rows, p_min, delta) -> (lower,
#: upper)``: bounds from the learner's :class:`~.samples.Samples` on the probability of
#: ``rows`` and on Pmax, holding with probability >= 1 - delta;
#: :func:`ltlrl.verify.certify_plan` is the one ``ltlrl.learn`` passes.
Certifier = Callable[[LearnerSpec, Samples, np.ndarray, float, float], tuple[float, float]]

#: Escalate when the estimate's Pmax is below this.
ESCALATE_BELOW = 1.0 - 1e-9

#: Why the learner samples again (its ``why`` entry) and the stage that names it.
WHY_EXPLORE, WHY_ESCALATE, WHY_TOP_UP, WHY_LABELS, WHY_CERTIFY, WHY_BUDGET = range(6)
WHY_STAGES = (
    "exploring",
    "exploring every choice",
    "topping up",
    "topping up labels",
    "",
    "budget spent",
)

#: One row per plan round (the learner's ``plans`` table, its learning curve): the
#: samples so far, the episodes, the estimate's Pmax U(x0), and the certificate of the
#: plan from those samples (lower bound on its probability, upper bound on Pmax; NaN
#: without a certifier).
PLAN_COLUMNS = ("steps", "episodes", "estimate", "lower_bound", "upper_bound")


@dataclass(frozen=True, eq=False)
class ModelBasedTables:
    """The learner's own arrays in its :class:`~.state.LearningState`, typed: the very
    objects of the state's ``extra`` (saved as ``extra_NAME``), changed in place by the
    kernel and the plan rounds, never replaced. The learning curve ``plans`` grows, so
    it is not one of them (:func:`plans_of`)."""

    mreq: np.ndarray  # int64 per MDP choice: draws required before it is known
    out_s: np.ndarray  # int64 (choices, max_outcomes): distinct outcomes' states,
    out_l: np.ndarray  # ... label indices,
    out_n: np.ndarray  # ... and draws
    n_out: np.ndarray  # int64 per choice: distinct outcomes stored
    live: np.ndarray  # int8 per state: some unknown choice is reachable from it
    phase: np.ndarray  # int64[PH_SIZE]: phase counters (model_based_kernel.PH_*)
    value: np.ndarray  # float64[1]: the last plan's U(x0)
    rows: np.ndarray  # int32 per key: the last plan
    values: np.ndarray  # float64 per key: the estimate's optimal probability
    cert: np.ndarray  # the last certificate round: lower, upper, its δ, rounds done
    why: np.ndarray  # int64[1]: why the learner samples (WHY_*)

    @classmethod
    def fresh(cls, spec: LearnerSpec, m: int, max_outcomes: int) -> dict[str, np.ndarray]:
        """A fresh run's arrays, as the state's ``extra`` holds them (but ``plans``, which
        :meth:`of` adds): every choice needs ``m`` draws, and stores up to
        ``max_outcomes`` distinct outcomes."""
        nc, K = len(spec.choice_action), max_outcomes
        phase = np.zeros(PH_SIZE, dtype=np.int64)
        phase[PH_CHANGED] = 1
        return {
            "mreq": np.full(nc, m, dtype=np.int64),
            "out_s": np.zeros((nc, K), dtype=np.int64),
            "out_l": np.zeros((nc, K), dtype=np.int64),
            "out_n": np.zeros((nc, K), dtype=np.int64),
            "n_out": np.zeros(nc, dtype=np.int64),
            "live": np.ones(spec.num_states, dtype=np.int8),
            "phase": phase,
            "value": np.zeros(1),
            "rows": np.zeros(spec.num_keys, dtype=np.int32),
            "values": np.zeros(spec.num_keys),
            "cert": np.array([0.0, 1.0, 0.0, 0.0]),
            "why": np.zeros(1, dtype=np.int64),
        }

    @classmethod
    def of(cls, state: LearningState) -> ModelBasedTables | None:
        """The typed view of ``state``'s arrays (None if it holds no model-based
        learner's tables); adds the entries older states lack."""
        x = state.extra
        names = [f.name for f in dataclasses.fields(cls)]
        if any(n not in x for n in names if n != "why"):
            return None
        x.setdefault("why", np.zeros(1, dtype=np.int64))
        x.setdefault("plans", np.zeros((0, len(PLAN_COLUMNS))))
        return cls(**{n: x[n] for n in names})

    def samples(self, state: LearningState, levels: tuple[int, ...]) -> Samples:
        """The draws recorded in ``state`` (not copies); ``levels`` the fixed values of
        ``mreq``."""
        return Samples(
            N=state.counts,
            mreq=self.mreq,
            out_s=self.out_s,
            out_l=self.out_l,
            out_n=self.out_n,
            n_out=self.n_out,
            init_count=state.init_count,
            levels=tuple(int(v) for v in levels),
            steps=state.steps,
        )

    def explore_tables(self, state: LearningState) -> ExploreTables:
        """The kernel's bundle of these arrays and ``state``'s X, N, initial labels."""
        return ExploreTables(
            state.q,
            state.counts,
            self.mreq,
            self.out_s,
            self.out_l,
            self.out_n,
            self.n_out,
            self.live,
            state.init_count,
            self.phase,
            self.value,
        )


def plans_of(state: LearningState) -> np.ndarray:
    """The learning curve of a model-based run, one row per plan round
    (:data:`PLAN_COLUMNS`; no rows for another learner's state)."""
    return state.extra.get("plans", np.zeros((0, len(PLAN_COLUMNS))))


def record_certificate(state: LearningState, lower: float, upper: float) -> None:
    """Put the run's final certificate into the learning curve's last row when that row
    is the final plan (same samples) and holds no bounds yet."""
    plans = plans_of(state)
    if len(plans) and plans[-1, 0] == state.steps and np.isnan(plans[-1, 3]):
        plans[-1, 3:5] = lower, upper


def sample_levels(settings: ModelBased, spec: LearnerSpec) -> tuple[int, ...]:
    """The fixed draws a known choice can hold in a run with ``settings`` on ``spec``
    (the certificate's levels: m, m2 and its doublings)."""
    return settings.cert_levels(settings.top_up_samples(len(spec.choice_action), spec.num_states))


def learned_samples(state: LearningState, spec: LearnerSpec, settings: ModelBased) -> Samples:
    """The draws of the model-based run ``state`` (ValueError for another learner's)."""
    tables = ModelBasedTables.of(state)
    if tables is None:
        raise ValueError("the state holds no model-based learner's sample tables")
    return tables.samples(state, sample_levels(settings, spec))


def collect(
    simulator: Simulator,
    spec: LearnerSpec,
    per_choice: int,
    *,
    seed: int = 0,
    tau: int = 1000,
    budget: int | None = None,
    settings: ModelBased | None = None,
) -> Samples:
    """Fresh draws for a certificate: explore as the learner does (``settings``, default
    the :class:`~.settings.ModelBased` defaults) until every choice reachable from s0
    through observed outcomes has ``per_choice`` recorded draws, or ``budget`` steps
    (default 20 · per_choice per choice) are spent. No plan, no automaton."""
    cfg = settings if settings is not None else ModelBased()
    nc = len(spec.choice_action)
    if budget is None:
        budget = 20 * per_choice * nc
    state = _fresh_state(spec, per_choice, cfg.max_outcomes, seed, {})
    tables = ModelBasedTables.of(state)
    assert tables is not None
    explore_episodes(
        simulator.data,
        spec.choice_ptr,
        spec.initial_state,
        tables.explore_tables(state),
        state.record(),  # (no curves)
        _explore_settings(cfg, tau, budget, nc),
        np.iinfo(np.int64).max,
    )
    return tables.samples(state, (int(per_choice),))


def _fresh_state(
    spec: LearnerSpec, m: int, max_outcomes: int, seed: int, record: dict[str, Any]
) -> LearningState:
    """A fresh run's state: every choice unknown (X = 1), needing ``m`` draws."""
    nc = len(spec.choice_action)
    state = LearningState.fresh(nc, spec.num_labels, seed_state(seed), record)
    state.q[:] = 1.0
    state.extra = ModelBasedTables.fresh(spec, m, max_outcomes)
    return state


def _explore_settings(cfg: ModelBased, tau: int, budget: int, num_choices: int) -> ExploreSettings:
    return ExploreSettings(
        tau=int(tau),
        step_budget=int(budget),
        gx=cfg.gamma_x,
        xcap=cfg.xcap,
        xtol=cfg.xtol,
        sweep_gap=int(cfg.sweep_gap * num_choices),
    )


class ModelBasedLearner:
    """The learner of the module docstring over the keys of ``spec``, with samples from
    ``simulator``; ``plan`` the injected planner (ValueError without one)."""

    name = "model-based"

    def __init__(
        self,
        spec: LearnerSpec,
        simulator: Simulator,
        settings: ModelBased,
        tau: int,
        identity: dict[str, Any],
        state: LearningState | None = None,
        plan: Planner | None = None,
        certify: Certifier | None = None,
    ):
        if plan is None:
            raise ValueError(
                "the model-based learner needs a planner: pass "
                "plan=ltlrl.verify.exact_plan (ltlrl.learn does)"
            )
        self.spec, self.sim, self.settings, self.tau = spec, simulator, settings, int(tau)
        self.plan, self.certify = plan, certify
        fields = learning_fields(settings)
        fields.pop("steps")
        record = {
            **fields,
            "tau": self.tau,
            "learner": self.name,
            "explore": "mdp/2",
            "num_keys": spec.num_keys,
            "width": spec.width,
            "labels": [int(x) for x in spec.labels],
            "num_states": spec.num_states,
            **identity,
        }
        nc = len(spec.choice_action)
        if state is None:
            seed = int(identity.get("seed", DEFAULT_SEED))
            state = _fresh_state(spec, settings.m, settings.max_outcomes, seed, record)
        tables = ModelBasedTables.of(state)
        state.require_compatible(
            record, ["it holds no model-based learner's sample tables"] if tables is None else []
        )
        assert tables is not None  # (require_compatible raised otherwise)
        self.state, self.x = state, tables
        simulator.attach(state)
        self._kernel = simulator.bind(explore_episodes)
        self.budget = settings.budget(nc, spec.num_states)
        self.m2 = settings.top_up_samples(nc, spec.num_states)
        #: The fixed sample counts a known choice can hold (the certificate's levels).
        self.levels = settings.cert_levels(self.m2)
        self._early: tuple[int, np.ndarray, float] | None = None
        self._owner = np.repeat(np.arange(spec.num_states), np.diff(spec.choice_ptr))

    def samples(self) -> Samples:
        """The draws recorded so far (the learner's live tables, not copies)."""
        return self.x.samples(self.state, self.levels)

    # -- the loop's questions -------------------------------------------------------
    def run(self, stop_episode: int) -> int:
        """Explore until episode ``stop_episode`` or until the phase ends, or make the
        plan round that is due; returns the episodes run. One step per call, so that the
        loop can report each stage (:meth:`stage`) before it starts; a phase that ends at
        ``stop_episode`` is planned at once (a run stopped there ends with its plan)."""
        phase = self.x.phase
        ran = 0
        if not phase[PH_DONE] and not phase[PH_FINISHED]:
            ran = self._explore(stop_episode)
            if phase[PH_DONE] and self.state.episodes < stop_episode:
                return ran  # the plan next: the loop says so first
        if phase[PH_DONE] and not phase[PH_FINISHED]:
            self._plan_round()
        return ran

    def stage(self) -> tuple[str, str]:
        """What the learner is doing and what decides when that ends, in words: the
        stage (exploring, planning, escalating, topping up, certifying, done) and, while
        it samples, how many choices within reach still lack their samples."""
        x, st = self.x, self.state
        phase, rounds = x.phase, int(x.phase[PH_ROUNDS])
        if phase[PH_FINISHED]:
            return "done", f"{rounds} plans"
        if phase[PH_DONE]:
            return "planning", f"plan {rounds + 1} on the estimate from {st.steps:,} samples"
        short = st.counts < x.mreq
        if not phase[PH_CHANGED]:  # the live states are up to date: only those in reach
            short &= x.live[self._owner] > 0
        wanted = int((x.mreq[short] - st.counts[short]).sum())
        detail = f"{int(short.sum()):,} choices in reach short of their samples ({wanted:,} more)"
        why = int(x.why[0])
        if why == WHY_CERTIFY:
            return f"certifying (round {int(x.cert[3]) + 1})", detail
        return WHY_STAGES[why], detail

    @property
    def converged(self) -> bool:
        return self.state.converged

    @property
    def finish_reason(self) -> str:
        """``"budget"`` when the step budget (or ``max_rounds``) ended the run while its
        rules still wanted samples, else ``"converged"``."""
        return "budget" if int(self.x.why[0]) == WHY_BUDGET else "converged"

    def greedy(self) -> np.ndarray:
        """The last plan's rows; before the first plan (a run stopped early), a plan on
        the samples so far (not recorded in the state: resuming is unaffected)."""
        x = self.x
        if x.phase[PH_ROUNDS] == 0:
            if self._early is None or self._early[0] != self.state.steps:
                rows, _, value = self.plan(estimate_model(self.spec, self.samples()), self.spec)
                self._early = (self.state.steps, np.asarray(rows, dtype=np.int32), float(value))
            return self._early[1].copy()
        return x.rows.copy()

    def value(self) -> float:
        """U(x0): the last estimate's Pmax (0 before the first plan)."""
        return float(self.x.value[0])

    def tables(self) -> tuple[np.ndarray, np.ndarray]:
        """(values, counts) per key and row entry for the run directory: at each key the
        last plan reaches from x0 in the estimate, its entry holds the estimate's optimal
        probability and the samples of its MDP choice (1 for an ε-jump); 0 elsewhere."""
        spec, x = self.spec, self.x
        if x.phase[PH_ROUNDS] == 0:
            none = np.zeros(0, dtype=np.int64)
            return spec.plan_tables(none, none, np.zeros(0), self.state.counts)
        rows = x.rows
        _, reached = self._plan_choices(rows)
        keys = np.nonzero(reached)[0]
        return spec.plan_tables(keys, rows[keys], x.values[keys], self.state.counts)

    # -- the two steps ----------------------------------------------------------------
    def _explore(self, stop_episode: int) -> int:
        st, spec = self.state, self.spec
        ran: int = self._kernel(
            self.sim.data,
            spec.choice_ptr,
            spec.initial_state,
            self.x.explore_tables(st),
            st.record(),
            _explore_settings(self.settings, self.tau, self.budget, len(st.counts)),
            stop_episode,
        )
        return ran

    def _plan_round(self) -> None:
        """Plan on the estimate, then escalate, top up or finish (module docstring)."""
        st, spec, cfg, x = self.state, self.spec, self.settings, self.x
        phase, N, mreq = x.phase, st.counts, x.mreq
        rows, values, value = self.plan(estimate_model(spec, self.samples()), spec)
        rows = np.asarray(rows, dtype=np.int32)
        if rows.shape != (spec.num_keys,) or np.shape(values) != (spec.num_keys,):
            raise ValueError(
                f"the planner returned {rows.shape} rows and "
                f"{np.shape(values)} values, not ({spec.num_keys},)"
            )
        x.rows[:] = rows
        x.values[:] = values
        x.value[0] = float(value)
        phase[PH_ROUNDS] += 1
        mreq_then = mreq.copy()  # what the plan's samples were sampled for
        bounds: tuple[float, float] | None = None
        out_of_budget = (
            int(st.progress[P_STEPS]) >= self.budget or phase[PH_ROUNDS] >= cfg.max_rounds
        )
        explore_again = False
        # Samples the rules still asked for when the budget ended (an exploration that
        # ended early included): the run then stops for its budget, not by convergence.
        wanted_more = phase[PH_DONE] == 2
        why = x.why
        if cfg.escalate and not phase[PH_ESCALATED] and value < ESCALATE_BELOW:
            phase[PH_ESCALATED] = 1
            np.maximum(mreq, self.m2, out=mreq)
            explore_again = not out_of_budget
            wanted_more |= out_of_budget
            why[0] = WHY_ESCALATE
        if not explore_again:
            used, reached = self._plan_choices(rows)
            if cfg.top_up == "states":  # every choice of a state the plan passes
                used = self._states_of(used)
            short = used & (N < self.m2)
            why[0] = WHY_TOP_UP
            if not short.any():
                short = self._label_short(reached)
                why[0] = WHY_LABELS
            if short.any() and not out_of_budget:
                mreq[short] = np.maximum(mreq[short], self.m2)
                explore_again = True
            wanted_more |= bool(short.any()) and out_of_budget
        if not explore_again and not out_of_budget:
            why[0] = WHY_CERTIFY
            if self.certify is not None and cfg.gap is not None:
                bounds = self._bounds(rows, mreq_then)
                explore_again = self._certificate_round(rows, bounds)
        if explore_again and bounds is None and self.certify is not None and cfg.plan_bounds:
            bounds = self._bounds(rows, mreq_then)
        # The learning curve; a last plan's bounds are the run's certificate
        # (record_certificate), not computed twice.
        row = [st.steps, st.episodes, float(value), *(bounds or (np.nan, np.nan))]
        st.extra["plans"] = np.vstack([plans_of(st), np.array(row, dtype=float)[None, :]])
        if explore_again:  # sweep before the next episode
            phase[PH_CHANGED], phase[PH_DONE], phase[PH_IDLE] = 1, 0, 1
        else:
            phase[PH_FINISHED] = 1
            st.progress[P_CONVERGED] = 1
            if wanted_more:
                why[0] = WHY_BUDGET

    def _bounds(self, rows: np.ndarray, mreq: np.ndarray) -> tuple[float, float]:
        """The certificate of ``rows`` from the samples so far, as they were drawn for
        ``mreq`` (the requirements before this round raised them)."""
        cfg, certify = self.settings, self.certify
        assert certify is not None  # called only with a certifier
        samples = dataclasses.replace(self.samples(), mreq=mreq)
        lower, upper = certify(self.spec, samples, rows, cfg.p_min, cfg.delta)
        return float(lower), float(upper)

    def _certificate_round(self, rows: np.ndarray, bounds: tuple[float, float]) -> bool:
        """Certify the plan (step 5 of the module docstring; ``bounds`` its certificate,
        computed with the plan); True to explore again with the samples of the plan's
        states doubled."""
        cfg, x = self.settings, self.x
        if self.certify is None or cfg.gap is None:
            return False
        r = int(x.cert[3])
        lower, upper = bounds
        x.cert[:] = (lower, upper, cfg.delta, r + 1)
        if (
            upper - lower <= cfg.gap
            or r + 1 >= cfg.cert_rounds
            or (cfg.certify_target is not None and lower >= cfg.certify_target)
        ):
            return False
        level = self.m2 << (r + 1)
        want = self._states_of(self._plan_choices(rows)[0]) & (self.state.counts < level)
        need = int((level - self.state.counts[want]).sum())
        if not want.any() or self.state.steps + 2 * need > self.budget:
            return False  # (twice the draws needed: room to walk between them)
        x.mreq[want] = np.maximum(x.mreq[want], level)
        return True

    def _label_short(self, reached: np.ndarray) -> np.ndarray:
        """Step 4's second half: the choices below m2 that lead (in their samples) into a
        state the plan reaches whose labels were drawn too rarely for a certificate
        (:meth:`~.settings.ModelBased.label_samples`); topping them up draws more."""
        spec, samples = self.spec, self.samples()
        states = np.zeros(spec.num_states, dtype=bool)
        states[spec.decode(np.nonzero(reached)[0])[0]] = True
        drawn = label_counts(spec, samples).sum(axis=1)
        rare = states & (drawn < self.settings.label_samples(spec.num_states, spec.num_labels))
        into = (rare[samples.out_s] & samples.stored()).any(axis=1)
        short: np.ndarray = into & (self.state.counts < self.m2)
        return short

    def _states_of(self, used: np.ndarray) -> np.ndarray:
        """Every choice of a state owning some ``used`` choice."""
        spec, owner = self.spec, self._owner
        return (np.bincount(owner, weights=used, minlength=spec.num_states) > 0)[owner]

    def _plan_choices(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Whether each MDP choice is used by ``rows`` from x0 in the estimate, and
        whether each key is reached."""
        spec, x = self.spec, self.x
        seen = label_counts(spec, self.samples()) > 0
        s0 = spec.initial_state
        if spec.initial_label >= 0:
            start = np.array([spec.initial_label], dtype=np.int64)
        else:
            start = np.nonzero(seen[s0])[0].astype(np.int64)
            if len(start) == 0:
                start = np.zeros(1, dtype=np.int64)
        e = spec.embedded
        return plan_choices(
            rows,
            seen,
            spec.choice_ptr,
            spec.state_actions,
            e.qt_jump_ptr,
            e.qt_jump,
            e.qt_next,
            spec.num_labels,
            spec.num_q * spec.num_frontiers,
            s0,
            start,
            spec.initial_qt,
            self.state.counts,
            x.out_s,
            x.n_out,
        )
