"""Maximal end components: structural properties on random products."""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from ltlrl.analysis import maximal_end_components, mec_decomposition, task_product
from ltlrl.analysis.policy import induced_chain
from tests.analysis.models import EXAMPLE1_TASK, example1
from tests.random_models import random_plmdp, random_task


def _products(seed, count):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        props = ("a", "b", "c")[: int(rng.integers(2, 4))]
        m = random_plmdp(rng, props=props)
        yield rng, task_product(m, random_task(rng, props))


def test_example1_mec():
    p = task_product(example1(), EXAMPLE1_TASK)
    (mec,) = maximal_end_components(p)
    assert mec.accepting and mec.marks == 0b11
    assert sorted(p.decode(int(x))[0] for x in mec.states) == ["s0", "s0", "s1", "s1", "s2", "s2"]
    # Every choice of those states is internal (the MEC is closed).
    assert len(mec.choices) == 12


def test_mecs_are_end_components():
    for _, p in _products(10, 60):
        owner = p.choice_state()
        full = (1 << p.acceptance_sets) - 1
        mecs = maximal_end_components(p)
        seen = np.zeros(p.num_states, dtype=bool)
        for mec in mecs:
            inside = np.zeros(p.num_states, dtype=bool)
            inside[mec.states] = True
            assert not seen[mec.states].any()  # disjoint
            seen[mec.states] = True
            assert inside[owner[mec.choices]].all()
            # Every state keeps a choice; internal choices stay inside.
            assert set(owner[mec.choices].tolist()) == set(mec.states.tolist())
            for c in mec.choices:
                succ = p.trans_next[p.trans_ptr[c] : p.trans_ptr[c + 1]]
                assert inside[succ].all()
            # Strongly connected through internal choices.
            rows, cols = [], []
            for c in mec.choices:
                for y in p.trans_next[p.trans_ptr[c] : p.trans_ptr[c + 1]]:
                    rows.append(owner[c])
                    cols.append(y)
            g = csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(p.num_states,) * 2)
            _, lab = connected_components(g, directed=True, connection="strong")
            assert len(set(lab[mec.states].tolist())) == 1
            marks = int(np.bitwise_or.reduce(p.choice_marks[mec.choices]))
            assert marks == mec.marks
            assert mec.accepting == (marks & full == full)
            # Maximal: no choice of a MEC state outside its internal ones stays inside.
            for x in mec.states:
                for c in range(p.choice_ptr[x], p.choice_ptr[x + 1]):
                    if c not in set(mec.choices.tolist()):
                        succ = p.trans_next[p.trans_ptr[c] : p.trans_ptr[c + 1]]
                        assert not inside[succ].all()


def test_bottom_sccs_of_policies_lie_in_mecs():
    """A BSCC of any memoryless policy is an end component, so it lies inside one MEC and
    uses only internal choices."""
    for rng, p in _products(11, 60):
        d = mec_decomposition(p)
        for _ in range(4):
            pol = p.choice_ptr[:-1] + (rng.random(p.num_states) * np.diff(p.choice_ptr)).astype(int)
            visited, M = induced_chain(p, pol)
            _, scc = connected_components(M, directed=True, connection="strong")
            coo = M.tocoo()
            leaving = set(scc[coo.row[scc[coo.row] != scc[coo.col]]].tolist())
            for k in set(scc.tolist()) - leaving:
                states = visited[scc == k]
                assert len(set(d.state_mec[states].tolist())) == 1
                assert d.state_mec[states[0]] >= 0
                assert d.internal[pol[states]].all()
