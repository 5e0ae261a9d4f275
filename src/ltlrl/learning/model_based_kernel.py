"""The numba parts of the model-based learner (:mod:`.model_based`).

* :func:`explore_sweep`: one Gauss–Seidel sweep of the exploration table Qx over every
  key (s, l, q, T) with (q, T) reachable from (q0, F). An MDP entry u of choice c is 0
  where the automaton has no edge (the sink), 1 while c is *unknown* (fewer than
  ``mreq[c]`` samples), else γ_x · Σ_o (n_o / N[c]) · max_u' Qx(s'_o, l'_o, q', T') over
  c's stored outcomes o; an ε-jump entry to q₂ is γ_x · max Qx(s, l, q₂, T). Entries are
  overwritten (α = 1).
* :func:`explore_episodes`: episodes from x0 that act greedily on Qx (exact ties
  uniform, ε = 0) and record every MDP step's outcome; the quiet stop of the module
  docstring of :mod:`.model_based`. Everything it changes lives in arrays passed in, so
  a run can be split into any number of calls without changing a bit.
* :func:`plan_choices`: the MDP choices a plan's rows can reach from x0 in the learner's
  own estimate (its support: stored outcomes, labels seen on entry).

The simulator is the opaque tuple ``sim``, handed unopened to
:func:`~ltlrl.learning.simulator.sample_reset` and
:func:`~ltlrl.learning.simulator.sample_step`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ltlrl.learning.kernel import P_EPISODES, P_STEPS, P_UPDATES, greedy
from ltlrl.learning.rng import load, store
from ltlrl.learning.simulator import sample_reset, sample_step

# Layout of the learner's phase counters (``phase``).
PH_QUIET = 0      # episodes in a row that took no unknown choice
PH_CHANGED = 1    # some choice became known since the last sweeps
PH_SOLVED = 2     # Qx fully solved since the last change
PH_DONE = 3       # the exploration phase ended: 0 no, 1 quiet stop, 2 step budget
PH_ROUNDS = 4     # plan rounds done
PH_ESCALATED = 5  # the escalation has happened
PH_FINISHED = 6   # the learner is done (the last plan is final)
PH_SIZE = 7

DONE_QUIET, DONE_BUDGET = 1, 2


@njit(cache=True, inline="always")
def _row_max(Q, row, n):
    best = Q[row]
    for i in range(1, n):
        if Q[row + i] > best:
            best = Q[row + i]
    return best


@njit(cache=True)
def explore_sweep(Qx, keys_s, keys_li, keys_qt, choice_ptr, state_actions, qt_jump_ptr,
                  qt_jump, qt_next, L, QNT, W, N, mreq, out_s, out_l, out_n, n_out, gx):
    """One sweep (module docstring); returns the largest change of an MDP entry."""
    delta = 0.0
    for kk in range(len(keys_s)):
        s = keys_s[kk]
        li = keys_li[kk]
        qt = keys_qt[kk]
        base = (s * L + li) * QNT
        row = (base + qt) * W
        nA = state_actions[s]
        nqt = qt_next[qt * L + li]
        for u in range(nA):
            if nqt < 0:
                t = 0.0
            else:
                c = choice_ptr[s] + u
                if N[c] < mreq[c]:
                    t = 1.0
                else:
                    t = 0.0
                    inv = 1.0 / N[c]
                    n2 = qt_jump_ptr[nqt + 1] - qt_jump_ptr[nqt]
                    for j in range(n_out[c]):
                        s2 = out_s[c, j]
                        r2 = ((s2 * L + out_l[c, j]) * QNT + nqt) * W
                        t += out_n[c, j] * inv * _row_max(Qx, r2, state_actions[s2] + n2)
                    t *= gx
            d = abs(t - Qx[row + u])
            if d > delta:
                delta = d
            Qx[row + u] = t
        jlo = qt_jump_ptr[qt]
        for j in range(qt_jump_ptr[qt + 1] - jlo):
            q2 = qt_jump[jlo + j]
            n2 = nA + qt_jump_ptr[q2 + 1] - qt_jump_ptr[q2]
            Qx[row + nA + j] = gx * _row_max(Qx, (base + q2) * W, n2)
    return delta


@njit(cache=True)
def explore_episodes(sim, choice_ptr, state_actions, qt_jump_ptr, qt_jump, qt_next,
                     qt_accepting, keys_s, keys_li, keys_qt, L, QNT, W, qt0,
                     Qx, cnt, N, mreq, out_s, out_l, out_n, n_out, init_count, rs, progress,
                     phase, value, curve_value, curve_reward, curve_accepting, curve_steps,
                     stop_episode, tau, step_budget, quiet_need, gx, xcap, xtol, solve_tol,
                     solve_max):
    """Run exploration episodes until episode ``stop_episode`` or the end of the phase
    (``phase[PH_DONE]`` set: quiet stop or step budget). Returns the episodes run.

    Arrays changed in place: Qx, cnt (visits per key entry), N, out_* (outcome tables),
    init_count, rs, progress (episodes, steps, -, sweeps), phase, the curves (value: the
    last plan's U(x0); reward 0; accepting steps; steps).
    """
    e = progress[P_EPISODES]
    ran = 0
    st = load(rs)
    cap = out_s.shape[1]
    while e < stop_episode and phase[PH_DONE] == 0:
        if progress[P_STEPS] >= step_budget:
            phase[PH_DONE] = DONE_BUDGET
            break
        if phase[PH_CHANGED]:
            for _ in range(xcap):
                progress[P_UPDATES] += 1
                if explore_sweep(Qx, keys_s, keys_li, keys_qt, choice_ptr, state_actions,
                                 qt_jump_ptr, qt_jump, qt_next, L, QNT, W, N, mreq, out_s,
                                 out_l, out_n, n_out, gx) < xtol:
                    break
            phase[PH_CHANGED] = 0
            phase[PH_SOLVED] = 0
        s, li, st = sample_reset(sim, st)
        init_count[li] += 1
        qt = qt0
        unknown = 0
        n_acc = 0
        n_steps = 0
        for _ in range(tau):
            nA = state_actions[s]
            jlo = qt_jump_ptr[qt]
            n = nA + qt_jump_ptr[qt + 1] - jlo
            row = ((s * L + li) * QNT + qt) * W
            u, st = greedy(Qx, row, n, st)
            cnt[row + u] += 1
            n_steps += 1
            if u >= nA:  # ε-jump: q only
                qt = qt_jump[jlo + u - nA]
                continue
            c = choice_ptr[s] + u
            if N[c] < mreq[c]:
                unknown += 1
            s2, li2, st = sample_step(sim, c, st)
            N[c] += 1
            if N[c] == mreq[c]:
                phase[PH_CHANGED] = 1
            k = n_out[c]
            found = False
            for j in range(k):
                if out_s[c, j] == s2 and out_l[c, j] == li2:
                    out_n[c, j] += 1
                    found = True
                    break
            if not found and k < cap:
                out_s[c, k] = s2
                out_l[c, k] = li2
                out_n[c, k] = 1
                n_out[c] = k + 1
            kk = qt * L + li
            nqt = qt_next[kk]
            if nqt < 0:  # the sink: the sample is recorded, the episode ends
                break
            if qt_accepting[kk]:
                n_acc += 1
            s = s2
            li = li2
            qt = nqt
        store(st, rs)
        e += 1
        ran += 1
        curve_value[e - 1] = value[0]
        curve_reward[e - 1] = 0.0
        curve_accepting[e - 1] = n_acc
        curve_steps[e - 1] = n_steps
        progress[P_EPISODES] = e
        progress[P_STEPS] += n_steps
        phase[PH_QUIET] = phase[PH_QUIET] + 1 if unknown == 0 else 0
        if phase[PH_QUIET] >= quiet_need:
            if phase[PH_SOLVED]:
                phase[PH_DONE] = DONE_QUIET
            else:  # solve Qx fully before trusting the quiet stop
                for _ in range(solve_max):
                    progress[P_UPDATES] += 1
                    if explore_sweep(Qx, keys_s, keys_li, keys_qt, choice_ptr, state_actions,
                                     qt_jump_ptr, qt_jump, qt_next, L, QNT, W, N, mreq,
                                     out_s, out_l, out_n, n_out, gx) < solve_tol:
                        break
                phase[PH_SOLVED] = 1
                phase[PH_QUIET] = 0
    return ran


@njit(cache=True)
def plan_choices(rows, seen_label, choice_ptr, state_actions, qt_jump_ptr, qt_jump, qt_next,
                 L, QNT, s0, start_labels, qt0, N, out_s, n_out):
    """Whether each MDP choice is taken by ``rows`` somewhere reachable from x0 in the
    estimate: successors s' of choice c are its stored outcomes (c itself if never
    tried: a self-loop), labels of s' those with ``seen_label[s', l]`` (label 0 if
    none), the sink ends a path."""
    used = np.zeros(choice_ptr[len(choice_ptr) - 1], dtype=np.bool_)
    seen = np.zeros(len(rows), dtype=np.bool_)
    stack = np.empty(len(rows), dtype=np.int64)
    top = 0
    for li in start_labels:
        k = (s0 * L + li) * QNT + qt0
        if not seen[k]:
            seen[k] = True
            stack[top] = k
            top += 1
    while top > 0:
        top -= 1
        k = stack[top]
        qt = k % QNT
        rest = k // QNT
        li = rest % L
        s = rest // L
        u = rows[k]
        nA = state_actions[s]
        if u >= nA:
            k2 = (s * L + li) * QNT + qt_jump[qt_jump_ptr[qt] + u - nA]
            if not seen[k2]:
                seen[k2] = True
                stack[top] = k2
                top += 1
            continue
        c = choice_ptr[s] + u
        used[c] = True
        nqt = qt_next[qt * L + li]
        if nqt < 0:
            continue
        m = n_out[c] if N[c] > 0 else 1
        for j in range(m):
            s2 = out_s[c, j] if N[c] > 0 else s
            any_label = False
            for l2 in range(L):
                if seen_label[s2, l2]:
                    any_label = True
                    k2 = (s2 * L + l2) * QNT + nqt
                    if not seen[k2]:
                        seen[k2] = True
                        stack[top] = k2
                        top += 1
            if not any_label:
                k2 = (s2 * L) * QNT + nqt
                if not seen[k2]:
                    seen[k2] = True
                    stack[top] = k2
                    top += 1
    return used
