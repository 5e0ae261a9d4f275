"""The model-based learner: directed exploration, then an exact plan on its own estimate.

Read top to bottom. The learner stores, per MDP choice c = (s, a), its sample count N[c]
and the multiset of observed outcomes (s', l') (at most ``max_outcomes`` distinct ones);
c is *unknown* while N[c] < mreq[c], mreq[c] = m at first.

1. **Explore** (:func:`.model_based_kernel.explore_episodes`): episodes of τ steps from
   x0 through the simulator, greedy on the count-optimistic exploration table Qx (an
   unknown choice is worth 1, a known one γ_x times the expected best value of its
   observed outcomes, the sink 0; Gauss–Seidel sweeps, :func:`~.model_based_kernel.
   explore_sweep`). Before an episode that follows a choice becoming known, at most
   ``xcap`` sweeps. After ``quiet_episodes`` episodes in a row without an unknown choice, Qx is
   solved fully (if it was not since the last change) and exploring goes on; a second
   quiet streak on a solved Qx ends the phase, as does the step budget.
2. **Plan**: the estimated PL-MDP (:func:`estimate_model`: p̂(s'|c) from c's outcomes
   pooled over labels, p̂(l|s') from every label seen on entering s' — and at s0 the
   initial labels —, a never-tried choice a self-loop) goes to the injected planner
   ``plan(estimate, spec) -> (rows, value)``; ``value`` is the estimate's Pmax U(x0).
   The learner cannot compute it itself (the exact analysis is not part of this layer);
   :func:`ltlrl.verify.exact_plan` is the planner ``ltlrl.learn`` passes.
3. **Escalate** (once): if U(x0) < 1 - 1e-9, mreq[c] = max(mreq[c], m2) everywhere and
   back to 1.
4. **Top up**: the MDP choices the plan takes from x0 in the estimate
   (:func:`~.model_based_kernel.plan_choices`) with fewer than m2 samples get mreq = m2,
   back to 1; when none is short (or after ``max_rounds`` plans, or with the step
   budget spent) the learner is done (``converged``) and its policy is the last plan.

Everything that continues a run (Qx as the state's ``q``, visit counts, generator, the
sample tables, mreq, phase counters, the last plan) lives in the
:class:`~.state.LearningState` (``extra``), so a run resumes bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ltlrl.learning.kernel import P_CONVERGED, P_STEPS, greedy_rows
from ltlrl.learning.model_based_kernel import (
    PH_CHANGED,
    PH_DONE,
    PH_ESCALATED,
    PH_FINISHED,
    PH_QUIET,
    PH_ROUNDS,
    PH_SIZE,
    PH_SOLVED,
    explore_episodes,
    plan_choices,
)
from ltlrl.learning.rng import seed_state
from ltlrl.learning.settings import ModelBased, learning_fields
from ltlrl.learning.simulator import Simulator
from ltlrl.learning.spec import LearnerSpec
from ltlrl.learning.state import LearningState
from ltlrl.models.builder import build_plmdp
from ltlrl.models.plmdp import PLMDP

#: The planner's contract: ``plan(estimate, spec) -> (rows, value)``, ``rows`` a row
#: entry (int) for every key of ``spec`` (the optimal memoryless strategy of the
#: estimate's EP-MDP; any entry where the estimate's product does not reach), ``value``
#: the estimate's Pmax from x0.
Planner = Callable[[PLMDP, LearnerSpec], tuple[np.ndarray, float]]

#: Escalate when the estimate's Pmax is below this.
ESCALATE_BELOW = 1.0 - 1e-9

_TABLES = ("N", "mreq", "out_s", "out_l", "out_n", "n_out", "phase", "value", "rows")


def label_counts(spec: LearnerSpec, out_s: np.ndarray, out_l: np.ndarray,
                 out_n: np.ndarray, n_out: np.ndarray, init_count: np.ndarray) -> np.ndarray:
    """Labels seen on entering each state, (S, L) counts; the initial labels count for s0
    unless the model fixes l0 (then they are no sample of p_L(s0))."""
    lab = np.zeros((spec.num_states, spec.num_labels), dtype=np.int64)
    used = np.arange(out_s.shape[1])[None, :] < n_out[:, None]
    np.add.at(lab, (out_s[used], out_l[used]), out_n[used])
    if spec.initial_label < 0:
        lab[spec.initial_state] += init_count
    return lab


def estimate_model(spec: LearnerSpec, N: np.ndarray, out_s: np.ndarray, out_l: np.ndarray,
                   out_n: np.ndarray, n_out: np.ndarray, init_count: np.ndarray) -> PLMDP:
    """The learner's own estimate of the PL-MDP, with the model's structure (states,
    choices, initial state and label): sample frequencies as probabilities (module
    docstring, step 2)."""
    lab = label_counts(spec, out_s, out_l, out_n, n_out, init_count)
    choices = []
    for s in range(spec.num_states):
        per_state = []
        for c in range(int(spec.choice_ptr[s]), int(spec.choice_ptr[s + 1])):
            succ: dict[int, int] = {}
            for j in range(int(n_out[c])):
                succ[int(out_s[c, j])] = succ.get(int(out_s[c, j]), 0) + int(out_n[c, j])
            if not succ or N[c] == 0:  # never tried: a self-loop
                succ = {s: 1}
            total = sum(succ.values())
            per_state.append((int(spec.choice_action[c]),
                              {t: n / total for t, n in succ.items()}))
        choices.append(per_state)
    labels = []
    for s in range(spec.num_states):
        total = int(lab[s].sum())
        if total == 0:  # never entered: the first label (unreachable in the estimate)
            labels.append({int(spec.labels[0]): 1.0})
        else:
            labels.append({int(spec.labels[li]): int(lab[s, li]) / total
                           for li in np.nonzero(lab[s])[0]})
    init_label = None if spec.initial_label < 0 else int(spec.labels[spec.initial_label])
    return build_plmdp(spec.state_names, spec.action_names, spec.initial_state, choices,
                       spec.props, labels, initial_label=init_label, name="estimate")


class ModelBasedLearner:
    """The learner of the module docstring over the keys of ``spec``, with samples from
    ``simulator``; ``plan`` the injected planner (ValueError without one)."""

    name = "model-based"

    def __init__(self, spec: LearnerSpec, simulator: Simulator, settings: ModelBased,
                 tau: int, identity: dict, state: LearningState | None = None,
                 plan: Planner | None = None):
        if plan is None:
            raise ValueError("the model-based learner needs a planner: pass "
                             "plan=ltlrl.verify.exact_plan (ltlrl.learn does)")
        self.spec, self.sim, self.settings, self.tau = spec, simulator, settings, int(tau)
        self.plan = plan
        fields = learning_fields(settings)
        fields.pop("steps")
        record = {**fields, "tau": self.tau, "learner": self.name,
                  "num_keys": spec.num_keys, "width": spec.width,
                  "labels": [int(x) for x in spec.labels], "num_states": spec.num_states,
                  **identity}
        nc = len(spec.choice_action)
        if state is None:
            state = LearningState.fresh(spec.num_keys * spec.width, spec.num_labels,
                                        seed_state(int(identity.get("seed", 0))), record)
            K = settings.max_outcomes
            phase = np.zeros(PH_SIZE, dtype=np.int64)
            phase[PH_CHANGED] = 1
            state.extra = {
                "N": np.zeros(nc, dtype=np.int64),
                "mreq": np.full(nc, settings.m, dtype=np.int64),
                "out_s": np.zeros((nc, K), dtype=np.int64),
                "out_l": np.zeros((nc, K), dtype=np.int64),
                "out_n": np.zeros((nc, K), dtype=np.int64),
                "n_out": np.zeros(nc, dtype=np.int64),
                "phase": phase,
                "value": np.zeros(1),
                "rows": np.zeros(spec.num_keys, dtype=np.int32),
            }
        else:
            missing = [k for k in _TABLES if k not in state.extra]
            state.require_compatible(record, ["it holds no model-based learner's sample "
                                              "tables"] if missing else [])
        self.state = state
        # Qx is swept over every key whose (q, T) is reachable from (q0, F).
        ks, kl, kq = np.meshgrid(np.arange(spec.num_states, dtype=np.int64),
                                 np.arange(spec.num_labels, dtype=np.int64),
                                 spec.reachable_qt.astype(np.int64), indexing="ij")
        self._keys = (ks.ravel().copy(), kl.ravel().copy(), kq.ravel().copy())
        self._widths = spec.row_widths()

    # -- the loop's questions -------------------------------------------------------
    def run(self, stop_episode: int) -> int:
        """Explore (and plan whenever a phase ends) until episode ``stop_episode`` or
        until done; returns the episodes run."""
        phase = self.state.extra["phase"]
        ran = 0
        while True:
            if phase[PH_DONE] and not phase[PH_FINISHED]:
                self._plan_round()
            if phase[PH_FINISHED]:
                break
            ran += self._explore(stop_episode)
            if not phase[PH_DONE]:  # stop_episode reached
                break
        return ran

    @property
    def converged(self) -> bool:
        return self.state.converged

    def greedy(self) -> np.ndarray:
        """The last plan's rows (before the first plan: greedy on Qx, lowest on ties)."""
        if self.state.extra["phase"][PH_ROUNDS] == 0:
            return greedy_rows(self.state.q.reshape(-1, self.spec.width), self._widths)
        return self.state.extra["rows"].copy()

    def value(self) -> float:
        """U(x0): the last estimate's Pmax (0 before the first plan)."""
        return float(self.state.extra["value"][0])

    # -- the two steps ----------------------------------------------------------------
    def _explore(self, stop_episode: int) -> int:
        st, spec, cfg, x = self.state, self.spec, self.settings, self.state.extra
        e = spec.embedded
        return explore_episodes(
            self.sim.data, spec.choice_ptr, spec.state_actions, e.qt_jump_ptr, e.qt_jump,
            e.qt_next, e.qt_accepting, *self._keys, spec.num_labels,
            spec.num_q * spec.num_frontiers, spec.width, spec.initial_qt,
            st.q, st.counts, x["N"], x["mreq"], x["out_s"], x["out_l"], x["out_n"],
            x["n_out"], st.init_count, st.rng, st.progress, x["phase"], x["value"],
            st.curve_value, st.curve_reward, st.curve_accepting, st.curve_steps,
            stop_episode, self.tau, cfg.step_budget, cfg.quiet_episodes, cfg.gamma_x, cfg.xcap,
            cfg.xtol, cfg.solve_tol, cfg.solve_sweeps)

    def _plan_round(self) -> None:
        """Plan on the estimate, then escalate, top up or finish (module docstring)."""
        st, spec, cfg, x = self.state, self.spec, self.settings, self.state.extra
        phase, N, mreq = x["phase"], x["N"], x["mreq"]
        estimate = estimate_model(spec, N, x["out_s"], x["out_l"], x["out_n"], x["n_out"],
                                  st.init_count)
        rows, value = self.plan(estimate, spec)
        rows = np.asarray(rows, dtype=np.int32)
        if rows.shape != (spec.num_keys,):
            raise ValueError(f"the planner returned {rows.shape} rows, not "
                             f"({spec.num_keys},)")
        x["rows"][:] = rows
        x["value"][0] = float(value)
        phase[PH_ROUNDS] += 1
        out_of_budget = (int(st.progress[P_STEPS]) >= cfg.step_budget
                         or phase[PH_ROUNDS] >= cfg.max_rounds)
        explore_again = False
        if cfg.escalate and not phase[PH_ESCALATED] and value < ESCALATE_BELOW:
            phase[PH_ESCALATED] = 1
            np.maximum(mreq, cfg.m2, out=mreq)
            explore_again = not out_of_budget
        if not explore_again:
            short = self._plan_choices(rows) & (N < cfg.m2)
            if short.any() and not out_of_budget:
                mreq[short] = np.maximum(mreq[short], cfg.m2)
                explore_again = True
        if explore_again:
            phase[PH_QUIET], phase[PH_CHANGED], phase[PH_SOLVED] = 0, 1, 0
            phase[PH_DONE] = 0
        else:
            phase[PH_FINISHED] = 1
            st.progress[P_CONVERGED] = 1

    def _plan_choices(self, rows: np.ndarray) -> np.ndarray:
        """Whether each MDP choice is used by ``rows`` from x0 in the estimate."""
        spec, x = self.spec, self.state.extra
        seen = label_counts(spec, x["out_s"], x["out_l"], x["out_n"], x["n_out"],
                            self.state.init_count) > 0
        s0 = spec.initial_state
        if spec.initial_label >= 0:
            start = np.array([spec.initial_label], dtype=np.int64)
        else:
            start = np.nonzero(seen[s0])[0].astype(np.int64)
            if len(start) == 0:
                start = np.zeros(1, dtype=np.int64)
        e = spec.embedded
        return plan_choices(rows, seen, spec.choice_ptr, spec.state_actions, e.qt_jump_ptr,
                            e.qt_jump, e.qt_next, spec.num_labels,
                            spec.num_q * spec.num_frontiers, s0, start, spec.initial_qt,
                            x["N"], x["out_s"], x["n_out"])
