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
in the :class:`~.state.LearningState` (``extra``), so a run resumes bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ltlrl.learning.kernel import P_CONVERGED, P_STEPS
from ltlrl.learning.model_based_kernel import (
    PH_CHANGED,
    PH_DONE,
    PH_ESCALATED,
    PH_FINISHED,
    PH_IDLE,
    PH_ROUNDS,
    PH_SIZE,
    explore_episodes,
    plan_choices,
)
from ltlrl.learning.rng import seed_state
from ltlrl.learning.settings import ModelBased, learning_fields
from ltlrl.learning.simulator import Simulator
from ltlrl.learning.spec import LearnerSpec
from ltlrl.learning.state import LearningState
from ltlrl.models.builder import plmdp_from_counts
from ltlrl.models.plmdp import PLMDP

#: The planner's contract: ``plan(estimate, spec) -> (rows, values, value)``: ``rows`` a
#: row entry (int) for every key of ``spec`` (the optimal memoryless strategy of the
#: estimate's EP-MDP; any entry where the estimate's product does not reach), ``values``
#: the estimate's optimal probability per key (0 where not reached), ``value`` the
#: estimate's Pmax from x0.
Planner = Callable[[PLMDP, LearnerSpec], tuple[np.ndarray, np.ndarray, float]]

#: The certifier's contract: ``certify(spec, state, levels, rows, p_min, delta) -> (lower,
#: upper)``: bounds from the learner's own sample tables in ``state`` (a known choice
#: holds one of ``levels`` draws) on the probability of ``rows`` and on Pmax, holding with
#: probability >= 1 - delta; :func:`ltlrl.verify.certify_plan` is the one
#: ``ltlrl.learn`` passes.
Certifier = Callable[
    [LearnerSpec, LearningState, tuple, np.ndarray, float, float], tuple[float, float]
]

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

_TABLES = (
    "mreq",
    "out_s",
    "out_l",
    "out_n",
    "n_out",
    "live",
    "phase",
    "value",
    "rows",
    "values",
    "cert",
)


def record_certificate(state: LearningState, lower: float, upper: float) -> None:
    """Put the run's final certificate into the learning curve's last row when that row
    is the final plan (same samples) and holds no bounds yet."""
    plans = state.extra.get("plans")
    if plans is not None and len(plans) and plans[-1, 0] == state.steps and np.isnan(plans[-1, 3]):
        plans[-1, 3:5] = lower, upper


def label_counts(
    spec: LearnerSpec,
    out_s: np.ndarray,
    out_l: np.ndarray,
    out_n: np.ndarray,
    n_out: np.ndarray,
    init_count: np.ndarray,
) -> np.ndarray:
    """Labels seen on entering each state, (S, L) counts; the initial labels count for s0
    unless the model fixes l0 (then they are no sample of p_L(s0))."""
    lab = np.zeros((spec.num_states, spec.num_labels), dtype=np.int64)
    used = np.arange(out_s.shape[1])[None, :] < n_out[:, None]
    np.add.at(lab, (out_s[used], out_l[used]), out_n[used])
    if spec.initial_label < 0:
        lab[spec.initial_state] += init_count
    return lab


def estimate_model(
    spec: LearnerSpec,
    N: np.ndarray,
    out_s: np.ndarray,
    out_l: np.ndarray,
    out_n: np.ndarray,
    n_out: np.ndarray,
    init_count: np.ndarray,
) -> PLMDP:
    """The learner's own estimate of the PL-MDP, with the model's structure (states,
    choices, initial state and label): sample frequencies as probabilities (module
    docstring, step 2)."""
    nc = len(N)
    owner = np.repeat(np.arange(spec.num_states), np.diff(spec.choice_ptr))
    used = (np.arange(out_s.shape[1])[None, :] < n_out[:, None]) & (N > 0)[:, None]
    cc, jj = np.nonzero(used)
    tried = np.zeros(nc, dtype=bool)
    tried[cc] = True
    # Never tried (or nothing stored): a self-loop of probability 1.
    loops = np.nonzero(~tried)[0]
    cc = np.concatenate([cc, loops])
    ss = np.concatenate([out_s[cc[: len(jj)], jj], owner[loops]]).astype(np.int64)
    nn = np.concatenate([out_n[cc[: len(jj)], jj], np.ones(len(loops), dtype=np.int64)])
    # Pool the outcomes of a choice over labels: one entry per (c, s').
    pair = cc.astype(np.int64) * spec.num_states + ss
    uniq, inv = np.unique(pair, return_inverse=True)
    counts = np.bincount(inv, weights=nn)
    tc = uniq // spec.num_states
    trans_ptr = np.zeros(nc + 1, dtype=np.int64)
    trans_ptr[1:] = np.cumsum(np.bincount(tc, minlength=nc))
    lab = label_counts(spec, out_s, out_l, out_n, n_out, init_count)
    lab[lab.sum(axis=1) == 0, 0] = 1  # never entered: the first label (unreachable)
    ls, li = np.nonzero(lab)
    label_ptr = np.zeros(spec.num_states + 1, dtype=np.int64)
    label_ptr[1:] = np.cumsum(np.bincount(ls, minlength=spec.num_states))
    init_label = None if spec.initial_label < 0 else int(spec.labels[spec.initial_label])
    return plmdp_from_counts(
        spec.state_names,
        spec.action_names,
        spec.initial_state,
        spec.choice_ptr,
        spec.choice_action,
        trans_ptr,
        uniq % spec.num_states,
        counts,
        spec.props,
        label_ptr,
        np.asarray(spec.labels, dtype=np.int64)[li],
        lab[ls, li],
        initial_label=init_label,
        name="estimate",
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
        identity: dict,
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
            state = LearningState.fresh(
                nc, spec.num_labels, seed_state(int(identity.get("seed", 0))), record
            )
            state.q[:] = 1.0  # every choice unknown
            K = settings.max_outcomes
            phase = np.zeros(PH_SIZE, dtype=np.int64)
            phase[PH_CHANGED] = 1
            state.extra = {
                "mreq": np.full(nc, settings.m, dtype=np.int64),
                "out_s": np.zeros((nc, K), dtype=np.int64),
                "out_l": np.zeros((nc, K), dtype=np.int64),
                "out_n": np.zeros((nc, K), dtype=np.int64),
                "n_out": np.zeros(nc, dtype=np.int64),
                "live": np.ones(spec.num_states, dtype=np.int8),
                "phase": phase,
                "value": np.zeros(1),
                "rows": np.zeros(spec.num_keys, dtype=np.int32),
                "values": np.zeros(spec.num_keys),
                # The last certificate round: lower, upper, its δ, rounds done.
                "cert": np.array([0.0, 1.0, 0.0, 0.0]),
            }
        else:
            missing = [k for k in _TABLES if k not in state.extra]
            state.require_compatible(
                record, ["it holds no model-based learner's sample tables"] if missing else []
            )
        self.state = state
        simulator.attach(state)
        self._kernel = simulator.bind(explore_episodes)
        self.budget = settings.budget(nc, spec.num_states)
        self.m2 = settings.top_up_samples(nc, spec.num_states)
        #: The fixed sample counts a known choice can hold (the certificate's levels).
        self.levels = settings.cert_levels(self.m2)
        self._early: tuple[int, np.ndarray, float] | None = None
        self._owner = np.repeat(np.arange(spec.num_states), np.diff(spec.choice_ptr))
        state.extra.setdefault("why", np.zeros(1, dtype=np.int64))  # older states lack it
        state.extra.setdefault("plans", np.zeros((0, len(PLAN_COLUMNS))))

    # -- the loop's questions -------------------------------------------------------
    def run(self, stop_episode: int) -> int:
        """Explore until episode ``stop_episode`` or until the phase ends, or make the
        plan round that is due; returns the episodes run. One step per call, so that the
        loop can report each stage (:meth:`stage`) before it starts; a phase that ends at
        ``stop_episode`` is planned at once (a run stopped there ends with its plan)."""
        phase = self.state.extra["phase"]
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
        x, st = self.state.extra, self.state
        phase, rounds = x["phase"], int(x["phase"][PH_ROUNDS])
        if phase[PH_FINISHED]:
            return "done", f"{rounds} plans"
        if phase[PH_DONE]:
            return "planning", f"plan {rounds + 1} on the estimate from {st.steps:,} samples"
        short = st.counts < x["mreq"]
        if not phase[PH_CHANGED]:  # the live states are up to date: only those in reach
            short &= x["live"][self._owner] > 0
        wanted = int((x["mreq"][short] - st.counts[short]).sum())
        detail = f"{int(short.sum()):,} choices in reach short of their samples ({wanted:,} more)"
        why = int(x["why"][0])
        if why == WHY_CERTIFY:
            return f"certifying (round {int(x['cert'][3]) + 1})", detail
        return WHY_STAGES[why], detail

    @property
    def converged(self) -> bool:
        return self.state.converged

    @property
    def finish_reason(self) -> str:
        """``"budget"`` when the step budget (or ``max_rounds``) ended the run while its
        rules still wanted samples, else ``"converged"``."""
        return "budget" if int(self.state.extra["why"][0]) == WHY_BUDGET else "converged"

    def greedy(self) -> np.ndarray:
        """The last plan's rows; before the first plan (a run stopped early), a plan on
        the samples so far (not recorded in the state: resuming is unaffected)."""
        x = self.state.extra
        if x["phase"][PH_ROUNDS] == 0:
            if self._early is None or self._early[0] != self.state.steps:
                st = self.state
                estimate = estimate_model(
                    self.spec,
                    st.counts,
                    x["out_s"],
                    x["out_l"],
                    x["out_n"],
                    x["n_out"],
                    st.init_count,
                )
                rows, _, value = self.plan(estimate, self.spec)
                self._early = (st.steps, np.asarray(rows, dtype=np.int32), float(value))
            return self._early[1].copy()
        return x["rows"].copy()

    def value(self) -> float:
        """U(x0): the last estimate's Pmax (0 before the first plan)."""
        return float(self.state.extra["value"][0])

    def tables(self) -> tuple[np.ndarray, np.ndarray]:
        """(values, counts) per key and row entry for the run directory: at each key the
        last plan reaches from x0 in the estimate, its entry holds the estimate's optimal
        probability and the samples of its MDP choice (1 for an ε-jump); 0 elsewhere."""
        spec, x = self.spec, self.state.extra
        W = spec.width
        q = np.zeros((spec.num_keys, W))
        counts = np.zeros((spec.num_keys, W), dtype=np.int64)
        if x["phase"][PH_ROUNDS] == 0:
            return q, counts
        rows = x["rows"]
        _, reached = self._plan_choices(rows)
        keys = np.nonzero(reached)[0]
        u = rows[keys].astype(np.int64)
        q[keys, u] = x["values"][keys]
        s = spec.decode(keys)[0]
        mdp = u < spec.state_actions[s]
        n = np.ones(len(keys), dtype=np.int64)
        n[mdp] = self.state.counts[spec.choice_ptr[s[mdp]] + u[mdp]]
        counts[keys, u] = n
        return q, counts

    # -- the two steps ----------------------------------------------------------------
    def _explore(self, stop_episode: int) -> int:
        st, spec, cfg, x = self.state, self.spec, self.settings, self.state.extra
        return self._kernel(
            self.sim.data,
            spec.choice_ptr,
            spec.initial_state,
            st.q,
            st.counts,
            x["mreq"],
            x["out_s"],
            x["out_l"],
            x["out_n"],
            x["n_out"],
            x["live"],
            st.init_count,
            st.rng,
            st.progress,
            x["phase"],
            x["value"],
            st.curve_value,
            st.curve_reward,
            st.curve_accepting,
            st.curve_steps,
            stop_episode,
            self.tau,
            self.budget,
            cfg.gamma_x,
            cfg.xcap,
            cfg.xtol,
            int(cfg.sweep_gap * len(st.counts)),
        )

    def _plan_round(self) -> None:
        """Plan on the estimate, then escalate, top up or finish (module docstring)."""
        st, spec, cfg, x = self.state, self.spec, self.settings, self.state.extra
        phase, N, mreq = x["phase"], st.counts, x["mreq"]
        estimate = estimate_model(
            spec, N, x["out_s"], x["out_l"], x["out_n"], x["n_out"], st.init_count
        )
        rows, values, value = self.plan(estimate, spec)
        rows = np.asarray(rows, dtype=np.int32)
        if rows.shape != (spec.num_keys,) or np.shape(values) != (spec.num_keys,):
            raise ValueError(
                f"the planner returned {rows.shape} rows and "
                f"{np.shape(values)} values, not ({spec.num_keys},)"
            )
        x["rows"][:] = rows
        x["values"][:] = values
        x["value"][0] = float(value)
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
        why = x["why"]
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
        x["plans"] = np.vstack([x["plans"], np.array(row, dtype=float)[None, :]])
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
        x, cfg, certify = self.state.extra, self.settings, self.certify
        assert certify is not None  # called only with a certifier
        now, x["mreq"] = x["mreq"], mreq
        try:
            lower, upper = certify(self.spec, self.state, self.levels, rows, cfg.p_min, cfg.delta)
        finally:
            x["mreq"] = now
        return float(lower), float(upper)

    def _certificate_round(self, rows: np.ndarray, bounds: tuple[float, float]) -> bool:
        """Certify the plan (step 5 of the module docstring; ``bounds`` its certificate,
        computed with the plan); True to explore again with the samples of the plan's
        states doubled."""
        cfg, x = self.settings, self.state.extra
        if self.certify is None or cfg.gap is None:
            return False
        r = int(x["cert"][3])
        lower, upper = bounds
        x["cert"][:] = (lower, upper, cfg.delta, r + 1)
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
        x["mreq"][want] = np.maximum(x["mreq"][want], level)
        return True

    def _label_short(self, reached: np.ndarray) -> np.ndarray:
        """Step 4's second half: the choices below m2 that lead (in their samples) into a
        state the plan reaches whose labels were drawn too rarely for a certificate
        (:meth:`~.settings.ModelBased.label_samples`); topping them up draws more."""
        spec, x = self.spec, self.state.extra
        states = np.zeros(spec.num_states, dtype=bool)
        states[spec.decode(np.nonzero(reached)[0])[0]] = True
        drawn = label_counts(
            spec, x["out_s"], x["out_l"], x["out_n"], x["n_out"], self.state.init_count
        ).sum(axis=1)
        rare = states & (drawn < self.settings.label_samples(spec.num_states, spec.num_labels))
        used = np.arange(x["out_s"].shape[1])[None, :] < x["n_out"][:, None]
        into = (rare[x["out_s"]] & used).any(axis=1)
        return into & (self.state.counts < self.m2)

    def _states_of(self, used: np.ndarray) -> np.ndarray:
        """Every choice of a state owning some ``used`` choice."""
        spec = self.spec
        owner = np.repeat(np.arange(spec.num_states), np.diff(spec.choice_ptr))
        return (np.bincount(owner, weights=used, minlength=spec.num_states) > 0)[owner]

    def _plan_choices(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Whether each MDP choice is used by ``rows`` from x0 in the estimate, and
        whether each key is reached."""
        spec, x = self.spec, self.state.extra
        seen = (
            label_counts(
                spec, x["out_s"], x["out_l"], x["out_n"], x["n_out"], self.state.init_count
            )
            > 0
        )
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
            x["out_s"],
            x["n_out"],
        )
