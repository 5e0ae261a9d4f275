"""HOA v1 input and output (the Hanoi Omega-Automata format).

:func:`write_hoa` prints an :class:`~ltlrl.automata.ldgba.LDGBA` with transition-based
(generalized) Büchi acceptance. ε-jumps have no HOA counterpart; as in Mungojerrie's
files, they are written as edges labelled by an extra atomic proposition named
``epsilon`` (appended after the automaton's own APs), and letter edges carry ``!epsilon``.

:func:`read_hoa` reads automata as written by Owl, Spot, Rabinizer and Mungojerrie:
explicit or implicit labels, state labels (``State: [label] q``, the label before the
state number as the HOA grammar has it), aliases, state- or transition-based marks,
and Büchi, generalized-Büchi or ``t`` acceptance. Conditions using ``Fin`` (parity,
Rabin, Streett, co-Büchi, ...) are rejected with an :class:`HOAError` that names them.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace
from typing import NamedTuple

from ltlrl.automata.ldgba import LDGBA, Cube, Edge, Guard
from ltlrl.errors import LtlrlError

EPSILON = "epsilon"
"""The reserved AP name whose edges are ε-jumps."""

_MAX_STATES = 10_000_000
_MAX_CUBES = 1 << 12  # per label and step of the disjunctive normal form


class HOAError(LtlrlError, ValueError):
    """Malformed or unsupported HOA text; ``line`` is the 1-based line, when known."""

    def __init__(self, message: str, line: int | None = None):
        super().__init__(message)
        self.line = line


def _error(line: int | None, message: str) -> HOAError:
    if line is None:
        return HOAError(message)
    return HOAError(f"line {line}: {message}", line)


# ---------------------------------------------------------------------------------
# Writing
# ---------------------------------------------------------------------------------


def _quote(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _cube_label(care: int, value: int) -> list[str]:
    lits = []
    i = 0
    while care >> i:
        if care >> i & 1:
            lits.append(str(i) if value >> i & 1 else f"!{i}")
        i += 1
    return lits


def _guard_label(guard: Guard, extra: str | None = None) -> str:
    """A guard as an HOA label over AP indices; ``extra`` is a literal conjoined to it."""
    if not guard:
        return "f"
    cubes = [_cube_label(c, v) for c, v in guard]
    if any(not lits for lits in cubes):
        return extra if extra is not None else "t"
    if extra is not None:
        if len(cubes) == 1:
            return "&".join(cubes[0] + [extra])
        body = " | ".join(
            "&".join(lits) if len(lits) == 1 else "(" + "&".join(lits) + ")" for lits in cubes
        )
        return f"({body})&{extra}"
    if len(cubes) == 1:
        return "&".join(cubes[0])
    return " | ".join(lits[0] if len(lits) == 1 else "(" + "&".join(lits) + ")" for lits in cubes)


def write_hoa(aut: LDGBA) -> str:
    """The automaton as HOA v1 text (ε-jumps as edges labelled by the AP ``epsilon``).

    Raises :class:`HOAError` when an AP of the automaton is itself named ``epsilon``:
    the name is reserved, and the text would not read back as the same automaton.
    """
    if EPSILON in aut.aps:
        raise HOAError(
            f'the proposition name "{EPSILON}" is reserved for ε-jumps in HOA '
            "output; rename the proposition (or use another --format)"
        )
    k = len(aut.aps)
    K = aut.acceptance_sets
    has_jumps = aut.jump_count > 0
    aps = list(aut.aps) + ([EPSILON] if has_jumps else [])
    lines = ["HOA: v1"]
    if aut.formula is not None:
        lines.append(f"name: {_quote(str(aut.formula))}")
    lines.append(f"States: {aut.num_states}")
    lines.append(f"Start: {aut.initial}")
    lines.append(" ".join([f"AP: {len(aps)}"] + [_quote(a) for a in aps]))
    lines.append("acc-name: Buchi" if K == 1 else f"acc-name: generalized-Buchi {K}")
    lines.append(f"Acceptance: {K} " + "&".join(f"Inf({i})" for i in range(K)))
    props = ["trans-labels", "explicit-labels", "trans-acc"]
    if not has_jumps and all(aut.is_deterministic_state(q) for q in aut.states):
        props.append("deterministic")
    lines.append("properties: " + " ".join(props))
    lines.append("--BODY--")
    eps_lit = f"!{k}" if has_jumps else None
    for q in aut.states:
        name = aut.names[q] if q < len(aut.names) else ""
        lines.append(f"State: {q} {_quote(name)}" if name else f"State: {q}")
        for e in aut.edges[q]:
            marks = (" {" + " ".join(str(m) for m in sorted(e.marks)) + "}") if e.marks else ""
            lines.append(f"[{_guard_label(e.guard, eps_lit)}] {e.target}{marks}")
        for t in aut.epsilon[q]:
            lines.append(f"[{k}] {t}")
    lines.append("--END--")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------
# Tokens
# ---------------------------------------------------------------------------------


class _Tok(NamedTuple):
    kind: str  # header, body, end, abort, string, int, ident, alias, punct, eof
    value: str
    line: int
    start: int
    stop: int


_TOKEN = re.compile(
    r"""(?P<ws>[^\S\n]+)
      | (?P<nl>\n)
      | (?P<comment>/\*)
      | (?P<string>"(?:[^"\\]|\\.)*")
      | (?P<marker>--(?:BODY|END|ABORT)--)
      | (?P<int>[0-9]+)
      | (?P<header>[A-Za-z_][A-Za-z0-9_-]*:)
      | (?P<ident>[A-Za-z_][A-Za-z0-9_-]*)
      | (?P<alias>@[A-Za-z0-9_-]+)
      | (?P<punct>[][{}()!&|])""",
    re.X | re.S,
)
_ESCAPE = re.compile(r"\\(.)", re.S)


def _skip_comment(text: str, i: int, line: int) -> tuple[int, int]:
    """Position and line after the (possibly nested) comment opened at ``i``."""
    start_line, depth, j = line, 1, i + 2
    while depth:
        op, cl = text.find("/*", j), text.find("*/", j)
        if cl < 0:
            raise _error(start_line, "unterminated comment: expected '*/'")
        if 0 <= op < cl:
            depth, k = depth + 1, op + 2
        else:
            depth, k = depth - 1, cl + 2
        line += text.count("\n", j, k)
        j = k
    return j, line


def _tokenize(text: str) -> list[_Tok]:
    toks: list[_Tok] = []
    i, n, line = 0, len(text), 1
    match = _TOKEN.match
    while i < n:
        m = match(text, i)
        if m is None:
            if text[i] == '"':
                raise _error(line, "unterminated string: expected a closing '\"'")
            if text.startswith("--", i):
                word = re.match(r"--[A-Za-z_]*-*", text[i:]).group(0)  # type: ignore[union-attr]
                raise _error(line, f"unexpected {word!r}: expected --BODY-- or --END--")
            if text[i] == "@":
                raise _error(line, "'@' must be followed by an alias name")
            raise _error(line, f"unexpected character {text[i]!r}")
        kind, j = m.lastgroup or "", m.end()
        if kind == "nl":
            line += 1
        elif kind == "comment":
            j, line = _skip_comment(text, i, line)
        elif kind == "string":
            body = m.group(0)[1:-1]
            toks.append(_Tok("string", _ESCAPE.sub(r"\1", body), line, i, j))
            line += body.count("\n")
        elif kind == "marker":
            word = m.group(0)[2:-2]
            toks.append(_Tok(word.lower(), word, line, i, j))
        elif kind == "header":
            toks.append(_Tok("header", m.group(0)[:-1], line, i, j))
        elif kind != "ws":
            toks.append(_Tok(kind, m.group(0), line, i, j))
        i = j
    toks.append(_Tok("eof", "", line, n, n))
    return toks


def _describe(t: _Tok) -> str:
    if t.kind == "eof":
        return "end of text"
    if t.kind == "header":
        return f"'{t.value}:'"
    if t.kind in ("body", "end", "abort"):
        return f"'--{t.value}--'"
    if t.kind == "string":
        return f'"{t.value}"'
    return f"'{t.value}'"


class _Stream:
    """A cursor over a token list (the whole text, or one header's values)."""

    def __init__(self, toks: list[_Tok], end_line: int):
        self.toks = toks
        self.i = 0
        self.end_line = end_line

    def peek(self) -> _Tok | None:
        return self.toks[self.i] if self.i < len(self.toks) else None

    def next(self) -> _Tok:
        t = self.peek()
        if t is None:
            raise _error(self.end_line, "unexpected end of header item")
        self.i += 1
        return t

    def here(self) -> _Tok:
        """The current token; past the last one, an end-of-item token."""
        t = self.peek()
        return t if t is not None else _Tok("eof", "", self.end_line, -1, -1)

    @property
    def line(self) -> int:
        t = self.peek()
        return t.line if t is not None else self.end_line

    def at(self, kind: str, value: str | None = None) -> bool:
        t = self.peek()
        return t is not None and t.kind == kind and (value is None or t.value == value)

    def expect(self, kind: str, value: str | None, what: str) -> _Tok:
        t = self.peek()
        if t is None or t.kind != kind or (value is not None and t.value != value):
            found = "end of header item" if t is None else _describe(t)
            raise _error(self.line, f"expected {what}, found {found}")
        self.i += 1
        return t


# ---------------------------------------------------------------------------------
# Boolean expressions (labels and acceptance conditions)
# ---------------------------------------------------------------------------------
# Label nodes: ("t",), ("f",), ("ap", i), ("alias", name, line), ("not", x),
# ("and", xs), ("or", xs). Acceptance nodes: ("t",), ("f",), ("Inf"|"Fin", i, negated),
# ("and", xs), ("or", xs).


def _parse_or(s: _Stream, atom) -> tuple:
    items = [_parse_and(s, atom)]
    while s.at("punct", "|"):
        s.next()
        items.append(_parse_and(s, atom))
    return items[0] if len(items) == 1 else ("or", items)


def _parse_and(s: _Stream, atom) -> tuple:
    items = [atom(s)]
    while s.at("punct", "&"):
        s.next()
        items.append(atom(s))
    return items[0] if len(items) == 1 else ("and", items)


def _label_atom(s: _Stream, n_aps: int, aliases: dict) -> tuple:
    t = s.peek()
    if t is None or t.kind == "eof":
        raise _error(s.line, "expected a label expression, found the end")
    if t.kind == "punct" and t.value == "!":
        s.next()
        return ("not", _label_atom(s, n_aps, aliases))
    if t.kind == "punct" and t.value == "(":
        s.next()
        inner = _parse_or(s, lambda st: _label_atom(st, n_aps, aliases))
        s.expect("punct", ")", "')'")
        return inner
    if t.kind == "ident" and t.value in ("t", "f"):
        s.next()
        return (t.value,)
    if t.kind == "int":
        s.next()
        i = int(t.value)
        if i >= n_aps:
            raise _error(
                t.line,
                f"AP index {i} out of range: the automaton has {n_aps} APs (0..{n_aps - 1})"
                if n_aps
                else f"AP index {i} out of range: the automaton has no APs",
            )
        return ("ap", i)
    if t.kind == "alias":
        s.next()
        if t.value not in aliases:
            raise _error(t.line, f"undefined alias {t.value}")
        return ("alias", t.value, t.line)
    raise _error(
        t.line, f"expected an AP index, t, f, !, ( or an @alias in a label, found {_describe(t)}"
    )


def _acc_atom(s: _Stream) -> tuple:
    t = s.peek()
    if t is None:
        raise _error(s.line, "expected an acceptance condition, found the end")
    if t.kind == "punct" and t.value == "(":
        s.next()
        inner = _parse_or(s, _acc_atom)
        s.expect("punct", ")", "')'")
        return inner
    if t.kind == "ident" and t.value in ("t", "f"):
        s.next()
        return (t.value,)
    if t.kind == "ident" and t.value in ("Inf", "Fin"):
        s.next()
        s.expect("punct", "(", "'(' after " + t.value)
        negated = s.at("punct", "!")
        if negated:
            s.next()
        i = int(s.expect("int", None, "an acceptance set number").value)
        s.expect("punct", ")", "')'")
        return (t.value, i, negated)
    raise _error(
        t.line,
        f"expected Inf(...), Fin(...), t, f or '(' in the acceptance "
        f"condition, found {_describe(t)}",
    )


def _acc_sets(node: tuple) -> set[int]:
    if node[0] in ("Inf", "Fin"):
        return {node[1]}
    if node[0] in ("and", "or"):
        return set().union(*(_acc_sets(c) for c in node[1]))
    return set()


def _inf_conjunction(node: tuple) -> list[int] | None:
    """The sets of a positive conjunction of Inf(i) (``t`` = no set), else None."""
    k = node[0]
    if k == "t":
        return []
    if k == "Inf" and not node[2]:
        return [node[1]]
    if k == "and":
        out: list[int] = []
        for c in node[1]:
            sub = _inf_conjunction(c)
            if sub is None:
                return None
            out.extend(sub)
        return out
    return None


def _cube_and(a: Cube, b: Cube) -> Cube | None:
    (c1, v1), (c2, v2) = a, b
    if (v1 ^ v2) & c1 & c2:
        return None
    return (c1 | c2, v1 | v2)


def _simplify(cubes: list[Cube]) -> list[Cube]:
    """Drop duplicates and cubes implied by (contained in) another cube."""
    uniq = sorted(set(cubes), key=lambda c: (c[0].bit_count(), c))
    kept: list[Cube] = []
    for c, v in uniq:
        if not any(c & kc == kc and v & kc == kv for kc, kv in kept):
            kept.append((c, v))
    return kept


class _TooLarge(Exception):
    """A label whose disjunctive normal form exceeds ``_MAX_CUBES`` cubes."""


class _Labels:
    """DNF conversion of label expressions, with alias expansion."""

    def __init__(self, aliases: dict[str, tuple]):
        self.aliases = aliases
        self.active: set[str] = set()

    def dnf(self, node: tuple, neg: bool = False) -> list[Cube]:
        k = node[0]
        if k == "t":
            return [] if neg else [(0, 0)]
        if k == "f":
            return [(0, 0)] if neg else []
        if k == "ap":
            b = 1 << node[1]
            return [(b, 0 if neg else b)]
        if k == "not":
            return self.dnf(node[1], not neg)
        if k == "alias":
            name = node[1]
            if name in self.active:
                raise _error(node[2], f"alias {name} is defined in terms of itself")
            self.active.add(name)
            try:
                return self.dnf(self.aliases[name], neg)
            finally:
                self.active.discard(name)
        conj = (k == "and") != neg  # De Morgan under negation
        parts = [self.dnf(c, neg) for c in node[1]]
        if not conj:
            if sum(map(len, parts)) > _MAX_CUBES:
                raise _TooLarge
            return _simplify([c for p in parts for c in p])
        acc: list[Cube] = [(0, 0)]
        for p in parts:
            if len(acc) * len(p) > _MAX_CUBES:
                raise _TooLarge
            acc = _simplify([r for a in acc for b in p if (r := _cube_and(a, b)) is not None])
            if not acc:
                break
        return acc


def _drop_bit(x: int, e: int) -> int:
    return (x & ((1 << e) - 1)) | ((x >> (e + 1)) << e)


# ---------------------------------------------------------------------------------
# Reading
# ---------------------------------------------------------------------------------


@dataclass
class _RawEdge:
    label: tuple | None
    target: int
    marks: list[int]
    line: int


@dataclass
class _RawState:
    label: tuple | None
    name: str
    marks: list[int]
    edges: list[_RawEdge]
    line: int


class _Reader:
    def __init__(self, text: str):
        self.text = text
        self.toks = _tokenize(text)
        self.s = _Stream(self.toks, self.toks[-1].line)

    # -- header ------------------------------------------------------------------
    def header(self) -> None:
        s = self.s
        first = s.peek()
        if first is None or first.kind != "header" or first.value != "HOA":
            raise _error(s.line, "expected 'HOA: v1' at the start of the automaton")
        items: list[tuple[_Tok, list[_Tok]]] = []
        while True:
            t = s.next()
            if t.kind == "body":
                self.body_line = t.line
                break
            if t.kind == "eof":
                raise _error(t.line, "missing --BODY--: the text ends inside the header")
            if t.kind != "header":
                raise _error(
                    t.line,
                    f"expected a header item such as 'States:' or '--BODY--', found {_describe(t)}",
                )
            vals = []
            while s.peek() is not None and s.here().kind not in (
                "header",
                "body",
                "eof",
                "end",
                "abort",
            ):
                vals.append(s.next())
            if s.at("end") or s.at("abort"):
                raise _error(s.line, f"missing --BODY--: found {_describe(s.here())} in the header")
            items.append((t, vals))
        self.n_states: int | None = None
        self.start: int | None = None
        self.start_line = 0
        self.aps: list[str] | None = None
        self.acc_name: str | None = None
        self.acceptance: tuple | None = None
        alias_items = []
        seen: dict[str, int] = {}
        for tok, vals in items:
            name, line = tok.value, tok.line
            end_line = vals[-1].line if vals else line
            v = _Stream(vals, end_line)
            if name in ("HOA", "States", "AP", "acc-name", "Acceptance", "name") and name in seen:
                raise _error(
                    line, f"header item '{name}:' given twice (first on line {seen[name]})"
                )
            seen.setdefault(name, line)
            if name == "HOA":
                ver = v.expect("ident", None, "a format version such as v1")
                if ver.value != "v1" and not ver.value.startswith("v1."):
                    raise _error(line, f"unsupported HOA version {ver.value}: expected v1")
            elif name == "States":
                self.n_states = int(v.expect("int", None, "the number of states").value)
                if not 0 < self.n_states <= _MAX_STATES:
                    raise _error(
                        line,
                        f"'States: {self.n_states}': ltlrl reads automata "
                        f"with 1 to {_MAX_STATES} states",
                    )
            elif name == "Start":
                if self.start is not None:
                    raise _error(
                        line,
                        "several initial states (a second 'Start:'): "
                        "ltlrl needs exactly one initial state",
                    )
                self.start = int(v.expect("int", None, "an initial state number").value)
                self.start_line = line
                if v.at("punct", "&"):
                    raise _error(
                        line, "conjunctive initial states (alternating automaton) are not supported"
                    )
            elif name == "AP":
                count = int(v.expect("int", None, "the number of APs").value)
                names = []
                while v.at("string"):
                    names.append(v.next().value)
                if len(names) != count:
                    raise _error(
                        line, f"'AP: {count}' announces {count} propositions but lists {len(names)}"
                    )
                dup = {a for a in names if names.count(a) > 1}
                if dup:
                    raise _error(line, f"AP {sorted(dup)[0]!r} is listed twice")
                self.aps = names
            elif name == "Alias":
                alias_items.append((line, v))
                continue
            elif name == "acc-name":
                self.acc_name = " ".join(t.value for t in vals)
                continue
            elif name == "Acceptance":
                v.expect("int", None, "the number of acceptance sets")
                self.acc_count = int(vals[0].value)
                self.acc_line = line
                if len(vals) > 1:
                    self.acc_text = " ".join(self.text[vals[1].start : vals[-1].stop].split())
                else:
                    self.acc_text = ""
                self.acceptance = _parse_or(v, _acc_atom)
            else:  # name:, tool:, properties:, controllable-AP:, unknown items
                continue
            if v.peek() is not None:
                raise _error(v.line, f"unexpected {_describe(v.here())} in '{name}:'")
        if self.aps is None:
            self.aps = []
        self.ap_names: list[str] = self.aps
        self.aliases: dict[str, tuple] = {}
        named: list[tuple[int, str, _Stream]] = []
        for line, v in alias_items:
            a = v.expect("alias", None, "an alias name such as @a").value
            if any(a == b for _, b, _ in named):
                raise _error(line, f"alias {a} is defined twice")
            named.append((line, a, v))
        known = {a: ("t",) for _, a, _ in named}
        for _line, a, v in named:
            self.aliases[a] = _parse_or(v, lambda st: _label_atom(st, len(self.ap_names), known))
            if v.peek() is not None:
                raise _error(v.line, f"unexpected {_describe(v.here())} in 'Alias:'")
        self.check_acceptance()

    def check_acceptance(self) -> None:
        if self.acceptance is None:
            raise _error(self.body_line, "missing 'Acceptance:' header item")
        bad = [i for i in _acc_sets(self.acceptance) if i >= self.acc_count]
        if bad:
            raise _error(
                self.acc_line,
                f"acceptance set {bad[0]} out of range: "
                f"'Acceptance: {self.acc_count}' allows "
                f"0..{self.acc_count - 1}",
            )
        sets = _inf_conjunction(self.acceptance)
        if sets is None:
            shown = (
                f'"{self.acc_name}" ({self.acc_text})' if self.acc_name else f'"{self.acc_text}"'
            )
            raise HOAError(
                f"unsupported acceptance condition {shown} on line "
                f"{self.acc_line}: ltlrl reads Büchi and generalized Büchi only",
                self.acc_line,
            )
        used = sorted(set(sets))
        self.set_map = {s: i for i, s in enumerate(used)}
        self.all_accepting = not used  # `t`: every run accepts

    # -- body --------------------------------------------------------------------
    def label(self) -> tuple:
        s = self.s
        s.expect("punct", "[", "'['")
        node = _parse_or(s, lambda st: _label_atom(st, len(self.ap_names), self.aliases))
        s.expect("punct", "]", "']' closing the label")
        return node

    def marks(self) -> list[int]:
        s = self.s
        s.expect("punct", "{", "'{'")
        out = []
        while s.at("int"):
            t = s.next()
            m = int(t.value)
            if m >= self.acc_count:
                raise _error(
                    t.line,
                    f"acceptance set {m} out of range: 'Acceptance: "
                    f"{self.acc_count}' allows 0..{self.acc_count - 1}"
                    if self.acc_count
                    else f"acceptance set {m} out of range: 'Acceptance: 0' has no sets",
                )
            out.append(m)
        s.expect("punct", "}", "an acceptance set number or '}'")
        return out

    def state_index(self, what: str) -> tuple[int, int]:
        t = self.s.expect("int", None, what)
        q = int(t.value)
        if self.n_states is not None and q >= self.n_states:
            raise _error(
                t.line,
                f"state {q} out of range: 'States: {self.n_states}' allows 0..{self.n_states - 1}",
            )
        return q, t.line

    def body(self) -> dict[int, _RawState]:
        s = self.s
        states: dict[int, _RawState] = {}
        self.max_target = -1
        while True:
            t = s.here()
            if t.kind == "end":
                s.next()
                break
            if t.kind == "abort":
                raise _error(t.line, "the automaton was aborted (--ABORT--)")
            if t.kind == "eof":
                raise _error(t.line, "missing --END--: the text ends inside the body")
            if not (t.kind == "header" and t.value == "State"):
                raise _error(t.line, f"expected 'State:' or '--END--', found {_describe(t)}")
            s.next()
            label = self.label() if s.at("punct", "[") else None
            q, line = self.state_index("a state number after 'State:'")
            if q in states:
                raise _error(line, f"state {q} is defined twice (first on line {states[q].line})")
            name = s.next().value if s.at("string") else ""
            marks = self.marks() if s.at("punct", "{") else []
            edges = []
            while True:
                t = s.here()
                if t.kind == "punct" and t.value == "[":
                    lab = self.label()
                elif t.kind == "int":
                    lab = None
                else:
                    break
                target, eline = self.state_index("a target state number")
                self.max_target = max(self.max_target, target)
                if s.at("punct", "&"):
                    raise _error(
                        s.line, "universal branching (alternating automaton) is not supported"
                    )
                emarks = self.marks() if s.at("punct", "{") else []
                edges.append(_RawEdge(lab, target, emarks, eline))
            states[q] = _RawState(label, name, marks, edges, line)
        t = s.here()
        if t.kind != "eof":
            raise _error(
                t.line,
                f"unexpected {_describe(t)} after --END--: ltlrl reads one automaton per text",
            )
        return states

    # -- assembly ----------------------------------------------------------------
    def build(self) -> LDGBA:
        self.header()
        states = self.body()
        if self.start is None:
            raise _error(self.body_line, "missing 'Start:': ltlrl needs exactly one initial state")
        if self.n_states is None:
            n = max([self.start, self.max_target, *states]) + 1
            if n > _MAX_STATES:
                raise _error(
                    self.body_line,
                    f"state index {n - 1} is too large without a 'States:' header item",
                )
        else:
            n = self.n_states
            if self.start >= n:
                raise _error(
                    self.start_line,
                    f"initial state {self.start} out of range: 'States: {n}' allows 0..{n - 1}",
                )
        aps = self.ap_names
        eps = aps.index(EPSILON) if EPSILON in aps else None
        full = (1 << len(aps)) - 1
        labels = _Labels(self.aliases)
        edges: list[list[Edge]] = [[] for _ in range(n)]
        jumps: list[list[int]] = [[] for _ in range(n)]
        names = [""] * n
        for q, st in states.items():
            names[q] = st.name
            if st.label is not None and any(e.label is not None for e in st.edges):
                bad = next(e for e in st.edges if e.label is not None)
                raise _error(
                    bad.line, f"state {q} has a state label, so its edges may not have labels"
                )
            implicit = st.label is None and any(e.label is None for e in st.edges)
            if implicit:
                if any(e.label is not None for e in st.edges):
                    raise _error(st.line, f"state {q} mixes labelled and unlabelled edges")
                if len(st.edges) != 1 << len(aps):
                    raise _error(
                        st.line,
                        f"state {q} has {len(st.edges)} edges with "
                        f"implicit labels; {len(aps)} APs need "
                        f"{1 << len(aps)}",
                    )
            for k, e in enumerate(st.edges):
                if implicit:
                    cubes = [(full, k)]
                else:
                    lab = st.label if st.label is not None else e.label
                    assert lab is not None  # not implicit: the state or every edge is labelled
                    try:
                        cubes = labels.dnf(lab)
                    except _TooLarge:
                        raise _error(
                            e.line,
                            f"the label of this edge of state {q} needs "
                            f"more than {_MAX_CUBES} cubes",
                        ) from None
                if eps is not None:
                    b = 1 << eps
                    letter = [(c, v) for c, v in cubes if not (c & b and v & b)]
                    if cubes and not letter:
                        jumps[q].append(e.target)
                        continue
                    cubes = [(_drop_bit(c, eps), _drop_bit(v, eps)) for c, v in letter]
                if self.all_accepting:
                    mk = frozenset({0})
                else:
                    mk = frozenset(
                        self.set_map[m] for m in (*st.marks, *e.marks) if m in self.set_map
                    )
                guard = ((0, 0),) if any(c == 0 for c, _ in cubes) else tuple(sorted(cubes))
                edges[q].append(Edge(guard, e.target, mk))
        out_aps = tuple(a for a in aps if a != EPSILON)
        aut = LDGBA(
            aps=out_aps,
            edges=tuple(tuple(r) for r in edges),
            epsilon=tuple(tuple(j) for j in jumps),
            acceptance_sets=max(1, len(self.set_map)),
            initial=self.start,
            names=tuple(names),
            formula=None,
        )
        return replace(aut, initial_component=aut.nondeterministic_part())


def read_hoa(text: str) -> LDGBA:
    """Read one HOA v1 automaton with Büchi, generalized-Büchi or ``t`` acceptance.

    Acceptance sets are renumbered to 0..K-1 in the order of the condition's set
    numbers; marks of sets the condition does not mention are dropped, and ``t``
    becomes K = 1 with every edge marked. An AP named ``epsilon`` is removed: an edge
    whose label implies it is an ε-jump (its marks are ignored), any other edge reads
    the letters of its label with ``epsilon`` false. ``initial_component`` holds the
    states that can reach a jump or a letter-nondeterministic state; ``formula`` is
    None. Every problem raises :class:`HOAError` with the line number.
    """
    reader = _Reader(text)
    try:
        return reader.build()
    except HOAError:
        raise
    except (ValueError, IndexError, KeyError, RecursionError) as exc:
        line = reader.s.line if reader.s.peek() is not None else reader.s.end_line
        raise _error(line, f"malformed HOA automaton ({exc})") from exc
