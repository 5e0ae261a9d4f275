"""Small helpers shared by the model tests."""

from __future__ import annotations

from ltlrl.models import PLMDP

MOVES = {"N": (-1, 0), "S": (1, 0), "E": (0, 1), "W": (0, -1)}
SIDES = {"N": ("W", "E"), "S": ("W", "E"), "E": ("N", "S"), "W": ("N", "S")}


def successors(model: PLMDP, state: str, action: str) -> dict[str, float]:
    """{next state name: probability} of ``action`` at ``state``."""
    s = model.state_names.index(state)
    for c in model.choices(s):
        if model.action_names[model.choice_action[c]] == action:
            nxt, prob = model.successors(c)
            return {model.state_names[int(t)]: float(p) for t, p in zip(nxt, prob)}
    raise KeyError(f"{action} not enabled at {state}")


def label_dist(model: PLMDP, state: str) -> dict[frozenset[str], float]:
    """{label set: probability} of ``state``."""
    s = model.state_names.index(state)
    sets, probs = model.labels(s)
    return {model.label_names(int(m)): float(p) for m, p in zip(sets, probs)}


def reference_motion(
    rows: int, cols: int, obstacles: set[tuple[int, int]], slip: float, r: int, c: int, action: str
) -> dict[str, float]:
    """The grid motion model written out cell by cell (independent of the loader)."""
    if action == "R":
        return {f"r{r}c{c}": 1.0}
    out: dict[str, float] = {}
    for d, p in [(action, 1 - slip)] + [(side, slip / 2) for side in SIDES[action]]:
        nr, nc = r + MOVES[d][0], c + MOVES[d][1]
        if not (0 <= nr < rows and 0 <= nc < cols) or (nr, nc) in obstacles:
            nr, nc = r, c
        name = f"r{nr}c{nc}"
        out[name] = out.get(name, 0.0) + p
    return {k: v for k, v in out.items() if v > 0}


def same_dist(a: dict, b: dict, tol: float = 1e-12) -> bool:
    return a.keys() == b.keys() and all(abs(a[k] - b[k]) <= tol for k in a)
