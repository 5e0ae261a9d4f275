"""The PL-MDP JSON format ``"format": "ltlrl-plmdp/1"``.

A JSON object with these keys (``?`` marks an optional key)::

    format         "ltlrl-plmdp/1"
    states         ["s0", "s1", ...]             unique, non-empty names
    actions        ["a", "b", ...]               unique, non-empty names
    initial        "s0"                          a state name
    transitions    [[state, action, next_state, prob], ...]
    labels         {"s1": [[["p", "q"], 0.3], [["p"], 0.7]], ...}
    initial_label? ["p"]                         fixes the first label; otherwise it is
                                                 drawn from the initial state's labels
    props?         ["p", "q"]                    declared propositions; otherwise the
                                                 sorted union of those used
    task?          "G F p"                       the LTL task of this model
    horizon?       100                           the episode length tau (an int >= 1)
    name?          "my model"                    defaults to the file's stem
    description?   free text (string or list of strings), ignored
    assumptions?   free text (string or list of strings), ignored

Semantics. Rows of ``transitions`` for the same (state, action) are summed per next
state; each (state, action) that has rows must sum to 1 (within 1e-9), and it is then an
enabled action of that state. Every state needs at least one enabled action. A state's
choices come in the order of ``actions``, successors sorted by state index. ``labels``
maps a state to a distribution over label sets (several entries for the same set are
summed); a state with no entry has the empty set with probability 1. A fresh label is
drawn every time a transition enters a state. Rows with probability 0 are dropped.

Every problem raises :class:`ModelError` naming the file and the place, e.g.
``model.json: transitions[3]: unknown state 's9'``.
"""

from __future__ import annotations

import json
import math
import os
from itertools import repeat
from typing import Any

import numpy as np

from ltlrl.models.builder import check_props, label_mask, read_source
from ltlrl.models.errors import ModelError
from ltlrl.models.plmdp import PLMDP

FORMAT = "ltlrl-plmdp/1"
TOLERANCE = 1e-9
_REQUIRED = ("format", "states", "actions", "initial", "transitions", "labels")
_OPTIONAL = ("initial_label", "props", "task", "horizon", "name", "description", "assumptions")


def _is_number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def _is_number_type(k: type) -> bool:
    return issubclass(k, int | float) and not issubclass(k, bool)


def _fmt(x: float) -> str:
    return f"{float(x):.12g}"


def _probability(x: Any, where: str) -> float:
    if not _is_number(x) or not math.isfinite(x):
        raise ModelError(f"{where}: probability must be a number, got {json.dumps(x)}")
    if not 0.0 <= x <= 1.0:
        raise ModelError(f"{where}: probability {_fmt(x)} outside [0, 1]")
    return float(x)


def _names(doc: dict[str, Any], key: str, src: str, what: str) -> list[str]:
    value = doc[key]
    if not isinstance(value, list) or not value:
        raise ModelError(f"{src}: {key}: expected a non-empty list of {what} names")
    seen: set[str] = set()
    for i, n in enumerate(value):
        if not isinstance(n, str) or not n:
            raise ModelError(f"{src}: {key}[{i}]: expected a non-empty string, got {json.dumps(n)}")
        if n in seen:
            raise ModelError(f"{src}: {key}[{i}]: duplicate {what} name {n!r}")
        seen.add(n)
    return value


def _prop_list(value: Any, where: str) -> list[str]:
    if not isinstance(value, list):
        raise ModelError(f"{where}: expected a list of proposition names, got {json.dumps(value)}")
    for p in value:
        if not isinstance(p, str) or not p:
            raise ModelError(
                f"{where}: proposition names must be non-empty strings, got {json.dumps(p)}"
            )
    return value


def load_plmdp_json(path_or_text: str | os.PathLike[str]) -> PLMDP:
    """Load and validate a ``ltlrl-plmdp/1`` JSON model (a file path or the JSON text)."""
    text, src, stem = read_source(path_or_text, (".json",))
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise ModelError(
            f"{src}: invalid JSON at line {e.lineno}, column {e.colno}: {e.msg}"
        ) from None
    return plmdp_from_dict(doc, src, default_name=stem)


def plmdp_from_dict(doc: Any, src: str = "<dict>", default_name: str = "") -> PLMDP:
    """Build a PLMDP from an already parsed ``ltlrl-plmdp/1`` document."""
    if not isinstance(doc, dict):
        raise ModelError(f"{src}: expected a JSON object at the top level")
    for key in _REQUIRED:
        if key not in doc:
            raise ModelError(f"{src}: missing key {key!r}")
    for key in doc:
        if key not in _REQUIRED and key not in _OPTIONAL:
            raise ModelError(
                f"{src}: unknown key {key!r} (known keys: {', '.join(_REQUIRED + _OPTIONAL)})"
            )
    if doc["format"] != FORMAT:
        raise ModelError(f"{src}: format: expected {FORMAT!r}, got {json.dumps(doc['format'])}")

    states = _names(doc, "states", src, "state")
    actions = _names(doc, "actions", src, "action")
    sidx = {n: i for i, n in enumerate(states)}
    aidx = {n: i for i, n in enumerate(actions)}

    initial = doc["initial"]
    if not isinstance(initial, str) or initial not in sidx:
        raise ModelError(f"{src}: initial: unknown state {json.dumps(initial)}")

    rows = doc["transitions"]
    if not isinstance(rows, list):
        raise ModelError(
            f"{src}: transitions: expected a list of [state, action, next_state, prob]"
        )
    arrays = _transition_arrays(rows, sidx, aidx)
    if arrays is None:  # something is wrong: find it row by row, in the file's order
        _check_rows(rows, sidx, aidx, src)
        raise ModelError(f"{src}: transitions: malformed")  # not reached
    choice_ptr, choice_action, trans_ptr, trans_next, trans_prob, sums = arrays
    bad = np.flatnonzero(np.abs(sums - 1.0) > TOLERANCE)
    if len(bad):
        c = int(bad[0])
        s = int(np.searchsorted(choice_ptr, c, side="right") - 1)
        raise ModelError(
            f"{src}: state {states[s]!r}, action {actions[int(choice_action[c])]!r}: "
            f"transition probabilities sum to {_fmt(sums[c])}, not 1"
        )
    idle = np.flatnonzero(np.diff(choice_ptr) == 0)
    if len(idle):
        raise ModelError(
            f"{src}: state {states[int(idle[0])]!r} has no enabled action (no transition leaves it)"
        )

    # labels
    labels_doc = doc["labels"]
    if not isinstance(labels_doc, dict):
        raise ModelError(
            f"{src}: labels: expected an object mapping state names to [[[prop, ...], prob], ...]"
        )
    raw: dict[int, list[tuple[list[str], float]]] = {}
    used: set[str] = set()
    for s, entries in labels_doc.items():
        where = f"{src}: labels[{s!r}]"
        if s not in sidx:
            raise ModelError(f"{src}: labels: unknown state {s!r}")
        if not isinstance(entries, list):
            raise ModelError(f"{where}: expected a list of [[prop, ...], prob]")
        if not entries:
            raise ModelError(f"{where}: empty label distribution")
        lst: list[tuple[list[str], float]] = []
        for j, e in enumerate(entries):
            w = f"{where}[{j}]"
            if not isinstance(e, list) or len(e) != 2:
                raise ModelError(f"{w}: expected [[prop, ...], prob], got {json.dumps(e)}")
            names = _prop_list(e[0], w)
            lst.append((names, _probability(e[1], w)))
            used.update(names)
        total = math.fsum(p for _, p in lst)
        if abs(total - 1.0) > TOLERANCE:
            raise ModelError(f"{where}: label probabilities sum to {_fmt(total)}, not 1")
        raw[sidx[s]] = lst

    init_label_names: list[str] | None = None
    if doc.get("initial_label") is not None:
        init_label_names = _prop_list(doc["initial_label"], f"{src}: initial_label")
        used.update(init_label_names)

    if doc.get("props") is not None:
        props = _prop_list(doc["props"], f"{src}: props")
        if len(set(props)) != len(props):
            dup = next(p for i, p in enumerate(props) if p in props[:i])
            raise ModelError(f"{src}: props: duplicate proposition {dup!r}")
        undeclared = sorted(used - set(props))
        if undeclared:
            raise ModelError(
                f"{src}: proposition {undeclared[0]!r} is used but not declared in props"
            )
    else:
        props = sorted(used)
    check_props(props, f"{src}: props")
    pidx = {p: i for i, p in enumerate(props)}

    label_ptr, label_set, label_prob = _label_arrays(raw, pidx, len(states))
    initial_label = None if init_label_names is None else label_mask(pidx, init_label_names)

    task = doc.get("task")
    if task is not None and not isinstance(task, str):
        raise ModelError(f"{src}: task: expected an LTL formula as a string")
    horizon = doc.get("horizon")
    if horizon is not None and (
        not isinstance(horizon, int) or isinstance(horizon, bool) or horizon < 1
    ):
        raise ModelError(f"{src}: horizon: expected a positive integer, got {json.dumps(horizon)}")
    name = doc.get("name", default_name)
    if not isinstance(name, str):
        raise ModelError(f"{src}: name: expected a string")
    for key in ("description", "assumptions"):
        v = doc.get(key)
        if v is not None and not (
            isinstance(v, str) or (isinstance(v, list) and all(isinstance(x, str) for x in v))
        ):
            raise ModelError(f"{src}: {key}: expected a string or a list of strings")

    model = PLMDP(
        state_names=tuple(states),
        action_names=tuple(actions),
        initial=sidx[initial],
        choice_ptr=choice_ptr,
        choice_action=choice_action,
        trans_ptr=trans_ptr,
        trans_next=trans_next,
        trans_prob=trans_prob,
        props=tuple(props),
        label_ptr=label_ptr,
        label_set=label_set,
        label_prob=label_prob,
        initial_label=initial_label,
        task=task,
        horizon=horizon,
        name=name,
    )
    try:
        model.validate()
    except ModelError as e:
        raise ModelError(f"{src}: {e}") from None
    return model


def _transition_arrays(rows: list[Any], sidx: dict[str, int], aidx: dict[str, int]):
    """The CSR arrays of well-formed ``transitions`` rows, in bulk: a state's choices by
    action index, successors by state index, repeated rows summed, zero entries dropped;
    with each choice's probability sum. None if any row is malformed."""
    T = len(rows)
    if T == 0:
        z = np.zeros(1, dtype=np.int64)
        return (
            np.zeros(len(sidx) + 1, dtype=np.int64),
            np.zeros(0, dtype=np.int32),
            z,
            np.zeros(0, dtype=np.int32),
            np.zeros(0),
            np.zeros(0),
        )
    if set(map(type, rows)) != {list} or set(map(len, rows)) != {4}:
        return None
    s_col, a_col, t_col, p_col = zip(*rows)
    if not all(_is_number_type(k) for k in set(map(type, p_col))):
        return None
    try:
        s = np.fromiter(map(sidx.get, s_col, repeat(-1)), dtype=np.int64, count=T)
        a = np.fromiter(map(aidx.get, a_col, repeat(-1)), dtype=np.int64, count=T)
        t = np.fromiter(map(sidx.get, t_col, repeat(-1)), dtype=np.int64, count=T)
    except TypeError:  # an unhashable name
        return None
    p = np.asarray(p_col, dtype=np.float64)
    if (s < 0).any() or (a < 0).any() or (t < 0).any():
        return None
    if not (np.isfinite(p).all() and (p >= 0).all() and (p <= 1).all()):
        return None
    S, A = len(sidx), len(aidx)
    choice = s * A + a
    order = np.lexsort((t, choice))
    choice, t, p = choice[order], t[order], p[order]
    new = np.r_[True, (choice[1:] != choice[:-1]) | (t[1:] != t[:-1])]
    first = np.flatnonzero(new)
    prob = np.add.reduceat(p, first)
    choice, t = choice[first], t[first]
    # Choices: distinct (state, action) pairs in order; their sums before dropping zeros.
    starts = np.flatnonzero(np.r_[True, choice[1:] != choice[:-1]])
    sums = np.add.reduceat(prob, starts)
    keys = choice[starts]
    choice_action = (keys % A).astype(np.int32)
    choice_ptr = np.zeros(S + 1, dtype=np.int64)
    np.cumsum(np.bincount(keys // A, minlength=S), out=choice_ptr[1:])
    owner = np.repeat(np.arange(len(keys)), np.diff(np.r_[starts, len(choice)]))
    keep = prob != 0
    trans_ptr = np.zeros(len(keys) + 1, dtype=np.int64)
    np.cumsum(np.bincount(owner[keep], minlength=len(keys)), out=trans_ptr[1:])
    return choice_ptr, choice_action, trans_ptr, t[keep].astype(np.int32), prob[keep], sums


def _check_rows(rows: list[Any], sidx: dict[str, int], aidx: dict[str, int], src: str) -> None:
    """Raise the error of the first malformed row of ``transitions``."""
    for i, row in enumerate(rows):
        where = f"{src}: transitions[{i}]"
        if not isinstance(row, list) or len(row) != 4:
            raise ModelError(
                f"{where}: expected [state, action, next_state, prob], got {json.dumps(row)}"
            )
        s, a, t, p = row
        if not isinstance(s, str) or s not in sidx:
            raise ModelError(f"{where}: unknown state {json.dumps(s)}")
        if not isinstance(a, str) or a not in aidx:
            raise ModelError(f"{where}: unknown action {json.dumps(a)}")
        if not isinstance(t, str) or t not in sidx:
            raise ModelError(f"{where}: unknown state {json.dumps(t)}")
        _probability(p, where)


def _label_arrays(
    raw: dict[int, list[tuple[list[str], float]]], pidx: dict[str, int], S: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """CSR label arrays: each state's entries by bitmask, repeated sets summed, zero
    entries dropped; a state without entries has the empty set with probability 1."""
    masks: dict[tuple[str, ...], int] = {}
    owner: list[int] = []
    sets: list[int] = []
    probs: list[float] = []
    for s, entries in raw.items():
        for names, p in entries:
            key = tuple(names)
            m = masks.get(key)
            if m is None:
                m = masks[key] = label_mask(pidx, names)
            owner.append(s)
            sets.append(m)
            probs.append(p)
    unlabelled = np.ones(S, dtype=bool)
    unlabelled[list(raw)] = False
    extra = np.flatnonzero(unlabelled)
    own = np.r_[np.asarray(owner, dtype=np.int64), extra]
    lab = np.r_[np.asarray(sets, dtype=np.int64), np.zeros(len(extra), dtype=np.int64)]
    pr = np.r_[np.asarray(probs, dtype=np.float64), np.ones(len(extra))]
    order = np.lexsort((lab, own))
    own, lab, pr = own[order], lab[order], pr[order]
    first = np.flatnonzero(np.r_[True, (own[1:] != own[:-1]) | (lab[1:] != lab[:-1])])
    pr = np.add.reduceat(pr, first)
    own, lab = own[first], lab[first]
    keep = pr != 0
    label_ptr = np.zeros(S + 1, dtype=np.int64)
    np.cumsum(np.bincount(own[keep], minlength=S), out=label_ptr[1:])
    return label_ptr, lab[keep], pr[keep]


def plmdp_to_dict(model: PLMDP) -> dict[str, Any]:
    """The ``ltlrl-plmdp/1`` document of a model (inverse of :func:`plmdp_from_dict`)."""
    S, A = model.state_names, model.action_names
    transitions: list[list[Any]] = []
    for s in range(model.num_states):
        for c in model.choices(s):
            nxt, prob = model.successors(c)
            a = A[model.choice_action[c]]
            transitions.extend([S[s], a, S[int(t)], float(p)] for t, p in zip(nxt, prob))
    labels = {}
    for s in range(model.num_states):
        sets, probs = model.labels(s)
        if len(sets) == 1 and sets[0] == 0:
            continue
        labels[S[s]] = [[sorted(model.label_names(int(m))), float(p)] for m, p in zip(sets, probs)]
    doc: dict[str, Any] = {
        "format": FORMAT,
        "name": model.name,
        "states": list(S),
        "actions": list(A),
        "initial": S[model.initial],
        "props": list(model.props),
        "transitions": transitions,
        "labels": labels,
    }
    if model.initial_label is not None:
        doc["initial_label"] = sorted(model.label_names(model.initial_label))
    if model.task is not None:
        doc["task"] = model.task
    if model.horizon is not None:
        doc["horizon"] = model.horizon
    return doc
