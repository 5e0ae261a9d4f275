"""The kernels' generator: xoshiro256** seeded by splitmix64."""

import numpy as np
import pytest

from ltlrl.learning.rng import below, load, next_u64, next_u64_t, seed_state, uniform

M = (1 << 64) - 1


def _splitmix(seed):
    x = seed
    out = []
    for _ in range(4):
        x = (x + 0x9E3779B97F4A7C15) & M
        z = x
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & M
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & M
        out.append(z ^ (z >> 31))
    return out


def _xoshiro(s):
    """Reference xoshiro256** on Python ints."""

    def rotl(x, k):
        return ((x << k) | (x >> (64 - k))) & M

    while True:
        result = (rotl((s[1] * 5) & M, 7) * 9) & M
        t = (s[1] << 17) & M
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = rotl(s[3], 45)
        yield result


def test_seed_expansion_is_splitmix64():
    assert [int(x) for x in seed_state(12345)] == _splitmix(12345)
    # The first splitmix64 output for seed 0 (a published test value).
    assert int(seed_state(0)[0]) == 0xE220A8397B1DCDAF
    with pytest.raises(ValueError):
        seed_state(-1)


def test_outputs_match_reference_xoshiro256starstar():
    st = seed_state(7)
    ref = _xoshiro([int(x) for x in st])
    for _ in range(50):
        assert int(next_u64(st)) == next(ref)


def test_tuple_form_matches_array_form():
    a = seed_state(3)
    t = tuple(np.uint64(int(v) & M) for v in load(a.copy()))
    for _ in range(20):
        x = next_u64(a)
        y, t = next_u64_t(t)
        t = tuple(np.uint64(int(v) & M) for v in t)  # back from numba's signed view
        assert int(x) == int(y) & M
    assert tuple(int(v) for v in a) == tuple(int(v) & M for v in t)


def test_uniform_and_below_ranges():
    st = seed_state(1)
    u = np.array([uniform(st) for _ in range(20000)])
    assert u.min() >= 0.0 and u.max() < 1.0
    assert abs(u.mean() - 0.5) < 0.01
    k = np.array([below(st, 5) for _ in range(20000)])
    assert set(np.unique(k)) == {0, 1, 2, 3, 4}
    assert np.allclose(np.bincount(k) / len(k), 0.2, atol=0.015)
