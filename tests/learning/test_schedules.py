"""Schedules do what :mod:`ltlrl.learning.schedules` says, in Python and in the kernel."""

import numpy as np
import pytest

from ltlrl import learn
from ltlrl.learning import Alpha, Epsilon, as_alpha, as_epsilon
from ltlrl.learning.kernel import epsilon_value
from tests.learning.models import loop, two_rooms


def learn_paper(model, task=None, **kw):
    """``learn`` with the paper's settings underneath the test's own."""
    return learn(model, task, "paper", **kw)


def test_epsilon_values_and_names():
    assert [Epsilon.inverse().value(e) for e in (1, 2, 10)] == [1.0, 0.5, 0.1]
    assert Epsilon.inverse(5).value(2) == 1.0 and Epsilon.inverse(5).value(10) == 0.5
    assert Epsilon.constant(0.3).value(99) == 0.3
    ex = Epsilon.exponential(0.8, 0.5, 0.1)
    assert [ex.value(e) for e in (1, 2, 3, 4)] == [0.8, 0.4, 0.2, 0.1]
    assert ex.value(10) == 0.1
    assert as_epsilon("inverse") == Epsilon.inverse()
    assert as_epsilon(0.2) == as_epsilon("0.2") == as_epsilon("constant:0.2")
    assert as_epsilon("exponential:0.8,0.5,0.1") == ex
    for sched in (Epsilon.inverse(3), Epsilon.constant(0.25), ex):
        kind, a, b, c = sched.code()
        for e in (1, 2, 7, 50):
            assert epsilon_value(kind, a, b, c, e) == pytest.approx(sched.value(e), rel=1e-15)
    with pytest.raises(ValueError):
        Epsilon.constant(1.5)


def test_alpha_values_and_names():
    assert Alpha.inverse_count().value(4) == 0.25
    assert Alpha.constant(0.1).value(1000) == 0.1
    assert Alpha.power(0.5).value(16) == 0.25
    assert Alpha.exponential(0.1, 0.5, 0.01).value(7, episode=3) == pytest.approx(0.025)
    assert as_alpha("inverse") == Alpha.inverse_count()
    assert as_alpha(0.05) == as_alpha("constant:0.05") == Alpha.constant(0.05)
    assert as_alpha("power:0.7") == Alpha.power(0.7)
    with pytest.raises(ValueError):
        as_alpha("power")


@pytest.mark.parametrize(
    "alpha",
    [
        Alpha.inverse_count(),
        Alpha.constant(0.3),
        Alpha.power(0.6),
        Alpha.exponential(0.5, 0.8, 0.2),
    ],
)
def test_kernel_applies_the_update_rule(alpha):
    """One state, one action, every step accepting: Q_n = Q + α_n (0.01 + 0.99 Q - Q)."""
    r = learn_paper(loop(), episodes=5, alpha=alpha, tolerance=0, verify=False)
    q, n = 0.0, 0
    expected = []
    for e in range(1, 6):
        for _ in range(10):
            n += 1
            target = (1.0 - 0.99) + 0.99 * q
            q += alpha.value(n, e) * (target - q)
        expected.append(q)
    assert r.curve_value == pytest.approx(expected, rel=1e-12)
    assert (r.curve_accepting == 10).all()
    assert r.curve_reward == pytest.approx(np.full(5, 10 * (1 - 0.99)))


def _accepting_fraction(r, episodes):
    return r.curve_accepting[episodes].sum() / r.curve_steps[episodes].sum()


def test_epsilon_controls_exploration():
    """Two rooms, G F a: greedy stays in A (every step accepting); a random action moves to
    B with probability 1/2, costing one non-accepting step: fraction 1 - ε/2."""
    m = two_rooms()
    const = learn_paper(m, episodes=10, steps=4000, epsilon=0.5, tolerance=0, verify=False)
    assert _accepting_fraction(const, slice(1, None)) == pytest.approx(0.75, abs=0.015)
    zero = learn_paper(m, episodes=10, steps=4000, epsilon=0.0, tolerance=0, verify=False)
    assert _accepting_fraction(zero, slice(1, None)) > 0.999
    inv = learn_paper(m, episodes=10, steps=4000, tolerance=0, verify=False)  # ε = 1/episode
    for e in (2, 4, 10):
        frac = inv.curve_accepting[e - 1] / inv.curve_steps[e - 1]
        assert frac == pytest.approx(1 - 1 / (2 * e), abs=0.025)


def test_convergence_stop():
    """α = 1: U_e = 1 - 0.99^(10 e); the run stops at the first e > 5 with
    |U_e - U_j| < 1e-3 · U_e for the 5 previous episodes."""
    r = learn_paper(loop(), episodes=1000, alpha=1.0, tolerance=1e-3, window=5)
    u = 1 - 0.99 ** (10 * np.arange(1, 1001))
    first = next(
        e
        for e in range(6, 1001)
        if all(abs(u[e - 1] - u[j]) < 1e-3 * u[e - 1] for j in range(e - 6, e - 1))
    )
    assert first == 65
    assert r.stop_reason == "converged" and r.episodes == first
    assert r.curve_value == pytest.approx(u[:first], rel=1e-9)
    # Resuming a converged run does not run further.
    again = learn_paper(loop(), episodes=1000, alpha=1.0, tolerance=1e-3, window=5, resume=r)
    assert again.stop_reason == "converged" and again.episodes_run == 0


def test_no_convergence_while_nothing_was_learned():
    r = learn_paper(loop(label=False), episodes=50, tolerance=1e-3, window=5)
    assert r.stop_reason == "budget" and r.value == 0.0
