"""Exact analysis of EP-MDPs: MECs, Pmax and an optimal strategy, the exact probability
of a policy, the paper's discounted objective, and a Monte-Carlo estimate.

Policies are arrays over product states of *global* choice indices
(``product.choice_ptr[x] <= policy[x] < product.choice_ptr[x+1]``); see
:func:`policy_from_local` for per-state offsets.
"""

from ltlrl.analysis.discounted import DiscountedResult, SweepPoint, gamma_sweep, reward_optimal
from ltlrl.analysis.lift import lift_strategy, max_probability_lifted
from ltlrl.analysis.mec import (
    MEC,
    MECDecomposition,
    accepting_mec_states,
    maximal_end_components,
    mec_decomposition,
)
from ltlrl.analysis.montecarlo import MonteCarloResult, monte_carlo_probability, wilson_interval
from ltlrl.analysis.pmax import (
    PmaxResult,
    max_probability,
    max_probability_each_state,
    max_probability_product,
)
from ltlrl.analysis.policy import (
    induced_chain,
    policy_flow,
    policy_from_local,
    policy_mdp_choices,
    policy_probability,
    policy_probability_product,
    policy_reach_probability,
    policy_state_probabilities,
    policy_visit_probability,
)
from ltlrl.analysis.reachability import ReachResult, max_reachability
from ltlrl.analysis.tasks import task_automaton, task_product

__all__ = [
    "MEC",
    "MECDecomposition",
    "maximal_end_components",
    "mec_decomposition",
    "accepting_mec_states",
    "ReachResult",
    "max_reachability",
    "PmaxResult",
    "max_probability",
    "max_probability_product",
    "max_probability_each_state",
    "max_probability_lifted",
    "lift_strategy",
    "policy_from_local",
    "policy_mdp_choices",
    "policy_probability",
    "policy_probability_product",
    "policy_state_probabilities",
    "policy_visit_probability",
    "policy_reach_probability",
    "policy_flow",
    "induced_chain",
    "DiscountedResult",
    "SweepPoint",
    "reward_optimal",
    "gamma_sweep",
    "MonteCarloResult",
    "monte_carlo_probability",
    "wilson_interval",
    "task_automaton",
    "task_product",
]
