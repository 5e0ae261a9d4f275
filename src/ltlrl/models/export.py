"""Export a PL-MDP as a PRISM model, for cross-checking with Storm or PRISM.

The PRISM model has two variables: ``s`` (the MDP state) and ``lab`` (the index of the
current label among the model's distinct labels). Every command of state s and action
a draws the next state and its label together, so the PRISM path s0 s1 ... carries
the same label sequence as the PL-MDP, and a PRISM label per proposition holds in the
(s, lab) pairs whose label contains it. The initial label, when random, is handled by
``initial_label_index`` (a PRISM model has one initial state): check from every
(s0, l) and weigh by p_L(s0, l).
"""

from __future__ import annotations

import numpy as np

from ltlrl.models.plmdp import PLMDP


def distinct_labels(model: PLMDP) -> np.ndarray:
    labels = np.unique(model.label_set)
    if model.initial_label is not None:
        labels = np.union1d(labels, [model.initial_label])
    return labels


def to_prism(model: PLMDP, initial_label_index: int = 0, safe_names: bool = True) -> str:
    """PRISM text of ``model`` starting in (initial, labels[initial_label_index]).

    With ``safe_names`` the propositions become PRISM labels ``p0, p1, ...`` (in the
    order of ``model.props``) and actions ``a0, a1, ...``, which any name survives.
    """
    labels = distinct_labels(model)
    lab_index = np.searchsorted(labels, model.label_set)
    S, L = model.num_states, len(labels)
    out = [
        "mdp",
        "",
        "module plmdp",
        f"  s : [0..{S - 1}] init {model.initial};",
        f"  lab : [0..{L - 1}] init {initial_label_index};",
    ]
    for s in range(S):
        for c in model.choices(s):
            a = int(model.choice_action[c])
            name = f"a{a}" if safe_names else model.action_names[a]
            terms = []
            nxt, prob = model.successors(c)
            for t, p in zip(nxt.tolist(), prob.tolist()):
                lo, hi = model.label_ptr[t], model.label_ptr[t + 1]
                for k in range(lo, hi):
                    q = float(p * model.label_prob[k])
                    terms.append(f"{q!r} : (s'={t}) & (lab'={int(lab_index[k])})")
            out.append(f"  [{name}] s={s} -> " + " + ".join(terms) + ";")
    out.append("endmodule")
    out.append("")
    for i, prop in enumerate(model.props):
        idx = [str(j) for j, m in enumerate(labels.tolist()) if m >> i & 1]
        cond = " | ".join(f"lab={j}" for j in idx) if idx else "false"
        name = f"p{i}" if safe_names else prop
        out.append(f'label "{name}" = {cond};')
    return "\n".join(out) + "\n"
