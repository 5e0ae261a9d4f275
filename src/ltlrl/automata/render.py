"""Human-readable renderings of automata: plain text and Graphviz DOT."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ltlrl.logic.formula import quote_atom

if TYPE_CHECKING:
    from ltlrl.automata.ldgba import LDGBA, Guard


def _cube_text(care: int, value: int, names) -> str:
    lits = []
    i = 0
    while care >> i:
        if care >> i & 1:
            lits.append(names[i] if value >> i & 1 else "!" + names[i])
        i += 1
    return " & ".join(lits) if lits else "true"


def guard_to_text(guard: Guard, aps) -> str:
    """A guard as a Spot-syntax Boolean formula over the proposition names."""
    if not guard:
        return "false"
    names = [quote_atom(a) for a in aps]
    cubes = [_cube_text(c, v, names) for c, v in guard]
    if len(cubes) == 1:
        return cubes[0]
    return " | ".join(f"({c})" if " & " in c else c for c in cubes)


def _marks_text(marks) -> str:
    return "{" + ",".join(str(m) for m in sorted(marks)) + "}" if marks else ""


def to_text(aut: LDGBA) -> str:
    """One block per state: its component, name, letter edges and ε-jumps."""
    s = aut.stats()
    lines = [
        f"LDGBA for {aut.formula}" if aut.formula is not None else "automaton",
        f"APs: {', '.join(aut.aps) or '(none)'}",
        f"states: {s['states']} ({s['initial_states']} initial-component), "
        f"jumps: {s['jumps']}, acceptance sets: {s['acceptance_sets']}, "
        f"epsilon-free states: {s['eps_free_states']}",
        f"initial state: {aut.initial}",
    ]
    for q in aut.states:
        part = "I" if q in aut.initial_component else "D"
        name = aut.names[q] if q < len(aut.names) else ""
        lines.append(f"state {q} [{part}] {name}".rstrip())
        for e in aut.edges[q]:
            marks = _marks_text(e.marks)
            lines.append(
                f"  [{guard_to_text(e.guard, aut.aps)}] -> {e.target}"
                + (f"  {marks}" if marks else "")
            )
        for t in aut.jumps(q):
            lines.append(f"  [epsilon] -> {t}")
    return "\n".join(lines) + "\n"


def _dot_escape(text: str) -> str:
    return text.replace("\\", "\\\\").replace('"', '\\"')


def to_dot(aut: LDGBA) -> str:
    """Graphviz DOT: initial component as ellipses, accepting component as boxes,
    ε-jumps dashed, acceptance marks in braces on the edge labels."""
    out = [
        "digraph ldgba {",
        "  rankdir=LR;",
        '  node [fontname="Helvetica"];',
        '  edge [fontname="Helvetica"];',
        '  init [shape=point, label=""];',
    ]
    for q in aut.states:
        shape = "ellipse" if q in aut.initial_component else "box"
        name = aut.names[q] if q < len(aut.names) else ""
        label = f"{q}\\n{_dot_escape(name)}" if name else str(q)
        out.append(f'  {q} [shape={shape}, label="{label}"];')
    out.append(f"  init -> {aut.initial};")
    for q in aut.states:
        for e in aut.edges[q]:
            label = _dot_escape(guard_to_text(e.guard, aut.aps))
            marks = _marks_text(e.marks)
            if marks:
                label += " " + marks
            out.append(f'  {q} -> {e.target} [label="{label}"];')
        for t in aut.jumps(q):
            out.append(f'  {q} -> {t} [label="ε", style=dashed];')
    out.append("}")
    return "\n".join(out) + "\n"
