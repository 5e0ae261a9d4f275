"""The paper's discounted objective on a known EP-MDP, solved exactly.

Per choice c: reward R(c) = 1 - r_F and discount γ(c) = r_F if c is accepting, else
R(c) = 0 and γ(c) = γ_F (eqs. 6-7; :meth:`EPMDP.rewards`). The optimal value is the
unique fixpoint of V(x) = max_c [R(c) + γ(c) Σ_x' p(x'|c) V(x')], with V in [0, 1].

Method: Howard policy iteration. Value iteration with γ_F close to 1 contracts by γ_F
per sweep (≈ 2·10^5 sweeps for 1e-10 at γ_F = 0.9999), so instead a few value-iteration
sweeps give an initial greedy policy, each policy is evaluated exactly by a sparse direct
solve of (I - diag(γ_π) P_π) V = R_π (regular since every γ < 1), and the policy is
switched wherever some choice is better than the current one by more than ``tol``; this
stops after finitely many rounds with a policy that no choice improves by more than
``tol``, so its value is within tol / (1 - max γ) of the optimum. The *greedy policy* is
that final policy (ties keep the earlier choice). Its exact satisfaction probability comes
from :func:`ltlrl.analysis.policy.policy_probability_product`; Theorem 1 of the paper says
it tends to Pmax as γ_F → 1 (with r_F suitably related to γ_F), and
:func:`gamma_sweep` shows where that stops holding for smaller γ_F.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from ltlrl.analysis.graph import choice_matrix
from ltlrl.analysis.policy import policy_probability_product
from ltlrl.product import EPMDP, PAPER_GAMMA_F, PAPER_R_F


@dataclass(eq=False)
class DiscountedResult:
    """``values`` V per product state, ``policy`` the greedy (optimal) policy as global
    choice indices, ``u0`` = Σ init_probs · V(init), ``probability`` the policy's exact
    satisfaction probability, ``rounds`` policy-iteration rounds."""

    values: np.ndarray
    policy: np.ndarray
    u0: float
    probability: float
    r_f: float
    gamma_f: float
    rounds: int
    seconds: float


@dataclass(frozen=True)
class SweepPoint:
    gamma_f: float
    r_f: float
    probability: float  # exact satisfaction probability of the reward-optimal policy
    u0: float  # optimal discounted value at x0


def _segments(product: EPMDP) -> np.ndarray:
    return np.asarray(product.choice_ptr[:-1], dtype=np.int64)


def _greedy(
    q: np.ndarray, starts: np.ndarray, current: np.ndarray | None, tol: float
) -> tuple[np.ndarray, np.ndarray]:
    """Per state: best Q and a policy switching from ``current`` only on improvements
    by more than ``tol`` (first maximiser otherwise)."""
    best = np.maximum.reduceat(q, starts)
    lengths = np.diff(np.append(starts, len(q)))
    pos = np.where(q >= np.repeat(best, lengths), np.arange(len(q)), len(q))
    arg = np.minimum.reduceat(pos, starts)
    if current is None:
        return best, arg
    keep = best <= q[current] + tol
    return best, np.where(keep, current, arg)


def reward_optimal(
    product: EPMDP,
    r_f: float = PAPER_R_F,
    gamma_f: float = PAPER_GAMMA_F,
    tol: float = 1e-10,
    *,
    warm_sweeps: int = 200,
    max_rounds: int = 10_000,
) -> DiscountedResult:
    """Optimal values and greedy policy of the discounted objective (module docstring),
    and that policy's exact satisfaction probability."""
    from scipy.sparse import diags, identity
    from scipy.sparse.linalg import spsolve

    if not (0.0 < r_f < 1.0 and 0.0 < gamma_f < 1.0):
        raise ValueError("r_F and γ_F must lie strictly between 0 and 1")
    t0 = time.perf_counter()
    n = product.num_states
    R, gam = product.rewards(r_f, gamma_f)
    P = choice_matrix(product)
    GP = diags(gam) @ P  # row c scaled by γ(c)
    GP = GP.tocsr()
    starts = _segments(product)
    V = np.zeros(n)
    for _ in range(warm_sweeps):
        V = np.maximum.reduceat(R + GP @ V, starts)
    _, pol = _greedy(R + GP @ V, starts, None, tol)
    rounds = 0
    eye = identity(n, format="csc")
    while True:
        rounds += 1
        V = spsolve((eye - GP[pol]).tocsc(), R[pol])
        V = np.atleast_1d(V)
        _, new = _greedy(R + GP @ V, starts, pol, tol)
        if (new == pol).all() or rounds >= max_rounds:
            break
        pol = new
    u0 = float(np.dot(product.init_probs, V[product.init_states]))
    prob = policy_probability_product(product, pol)
    return DiscountedResult(
        values=V,
        policy=pol,
        u0=u0,
        probability=prob,
        r_f=r_f,
        gamma_f=gamma_f,
        rounds=rounds,
        seconds=time.perf_counter() - t0,
    )


def gamma_sweep(
    product: EPMDP, gammas: Iterable[float], r_f: float = PAPER_R_F, tol: float = 1e-10
) -> list[SweepPoint]:
    """For each γ_F: the reward-optimal policy's exact probability and U(x0)."""
    out = []
    for g in gammas:
        res = reward_optimal(product, r_f=r_f, gamma_f=float(g), tol=tol)
        out.append(SweepPoint(gamma_f=float(g), r_f=r_f, probability=res.probability, u0=res.u0))
    return out
