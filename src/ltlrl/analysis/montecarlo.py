"""Monte-Carlo estimate of a policy's satisfaction probability, from simulation only.

For models known only as a simulator. Episodes start from x0 (drawn from
``init_probs``) and follow a memoryless deterministic policy (global choice indices, as
in :mod:`ltlrl.analysis.policy`) for ``horizon`` steps; all episodes step together as
numpy arrays.

The estimate is of a **finite-horizon proxy**, not of the LTL probability itself: an
episode counts as satisfying iff it takes at least one accepting step (``choice_accepting``)
during the last quarter of the horizon (steps ``horizon - horizon // 4`` .. ``horizon - 1``,
at least the last step) and never enters the sink. The proxy agrees with the true
probability when, within three quarters of the horizon, runs have almost surely settled
in a bottom component of the induced chain whose accepting steps recur with gaps shorter
than a quarter of the horizon; otherwise it is biased (e.g. long transients, or rare
accepting steps). The Wilson score interval covers the proxy's probability.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from statistics import NormalDist

import numpy as np

from ltlrl.analysis.graph import transition_owner
from ltlrl.product import EPMDP


@dataclass(frozen=True)
class MonteCarloResult:
    estimate: float  # successes / episodes
    low: float  # Wilson interval
    high: float
    successes: int
    episodes: int
    horizon: int
    confidence: float
    seconds: float

    def contains(self, p: float) -> bool:
        return self.low <= p <= self.high


def wilson_interval(successes: int, trials: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion."""
    if trials <= 0:
        return 0.0, 1.0
    z = NormalDist().inv_cdf(0.5 + confidence / 2.0)
    p = successes / trials
    denom = 1.0 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denom
    half = z * np.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denom
    return max(0.0, float(centre - half)), min(1.0, float(centre + half))


def monte_carlo_probability(
    product: EPMDP,
    policy: np.ndarray,
    episodes: int = 10_000,
    horizon: int = 1000,
    seed: int | None = 0,
    confidence: float = 0.95,
) -> MonteCarloResult:
    """Estimate the finite-horizon proxy (module docstring) of ``policy``'s probability."""
    if episodes < 1 or horizon < 1:
        raise ValueError("episodes and horizon must be positive")
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    policy = np.asarray(policy, dtype=np.int64)
    n = product.num_states
    if policy.shape != (n,):
        raise ValueError(f"a policy needs one entry per product state ({n})")
    valid = (policy >= product.choice_ptr[:-1]) & (policy < product.choice_ptr[1:])
    # Sampling table: transition t of choice c has key c + (cumulative probability of c's
    # transitions up to and including t); a draw c + u, u ~ U[0, 1), picks the first
    # transition whose key exceeds it.
    tc = transition_owner(product)
    cum = np.cumsum(product.trans_prob)
    first = product.trans_ptr[:-1]
    base = np.where(first > 0, cum[np.maximum(first - 1, 0)], 0.0)
    keys = tc + (cum - base[tc])
    last = product.trans_ptr[1:] - 1
    accepting = product.choice_accepting
    p0 = product.init_probs / product.init_probs.sum()
    x = rng.choice(product.init_states, size=episodes, p=p0)
    hit = np.zeros(episodes, dtype=bool)
    window = horizon - max(1, horizon // 4)
    for t in range(horizon):
        if not valid[x].all():
            bad = x[~valid[x]][0]
            raise ValueError(f"policy entry of product state {int(bad)} is not one of its choices")
        c = policy[x]
        if t >= window:
            hit |= accepting[c]
        idx = np.searchsorted(keys, c + rng.random(episodes), side="right")
        idx = np.minimum(np.maximum(idx, first[c]), last[c])
        x = product.trans_next[idx]
    ok = hit
    if product.sink >= 0:
        ok = hit & (x != product.sink)  # the sink is absorbing
    k = int(ok.sum())
    low, high = wilson_interval(k, episodes, confidence)
    return MonteCarloResult(
        estimate=k / episodes,
        low=low,
        high=high,
        successes=k,
        episodes=episodes,
        horizon=horizon,
        confidence=confidence,
        seconds=time.perf_counter() - t0,
    )
