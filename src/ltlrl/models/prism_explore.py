"""ltlrl's own explicit-state builder for PRISM programs (:mod:`ltlrl.models.prism_lang`).

The program is compiled once into flat arrays: each variable is a bit field of an int64
state key (``value - low`` in ``bits(high - low)`` bits, variables in Storm's valuation
order: globals, then each module's in declaration order); each expression is a short
stack-machine code (constants folded, ``&``/``|``/``?:`` short-circuited, ``x = c`` and
the other comparisons with a constant fused into one instruction). One compiled kernel,
:func:`_explore`, the same for every model, then explores breadth-first as Storm's
sparse builder does, so that state and choice numbers come out in Storm's order:

- a state's choices: its enabled local commands (unlabelled, or labelled with an action
  no other module has; modules in order, commands in order), then per synchronising
  action (in order of first appearance) the product of the enabled commands of the
  modules that have it (each combination one choice; none when one of these modules
  has no enabled command), the last module varying fastest;
- a choice's successors: the product of the commands' updates (probabilities
  multiplied, every assignment evaluated in the source state), zero probabilities
  skipped, equal successors merged, sorted by state number; new states are numbered in
  the order they are first met;
- a state without choices gets a self-loop (unlabelled), as Storm adds;
- a ``dtmc`` state with several choices gets one, their uniform mixture (as PRISM and
  Storm define DTMCs).

Errors found while exploring (an update leaving a variable's range, a command whose
probabilities do not sum to one, a negative probability) name the file and the line.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import numpy as np
from numba import njit

from ltlrl.models.errors import MissingConstantsError, ModelError
from ltlrl.models.prism_lang import Expr, PrismProgram, PrismUnsupported

__all__ = ["Built", "build"]

#: A PRISM value: int, double or bool (a bool is an int here, as in Python).
Value = int | float

# Opcodes. Operands: A (int64: variable, jump target, argument count), B (float64 constant).
CONST, VAR = 0, 1
VEQ, VNE, VLT, VLE, VGT, VGE = 2, 3, 4, 5, 6, 7  # variable A compared with constant B
EQ, NE, LT, LE, GT, GE = 8, 9, 10, 11, 12, 13
ADD, SUB, MUL, DIV, NEG, NOT = 14, 15, 16, 17, 18, 19
JF_KEEP, JT_KEEP, JF_POP, JMP = 20, 21, 22, 23  # jumps to A
MIN, MAX, FLOOR, CEIL, POW, MOD, LOG = 24, 25, 26, 27, 28, 29, 30
IFF, IMPLIES = 31, 32

PROB_TOLERANCE = 1e-6  # a command's probabilities must sum to 1 within this (Storm's)

_CMP = {"=": (EQ, VEQ), "!=": (NE, VNE), "<": (LT, VLT), "<=": (LE, VLE), ">": (GT, VGT)}
_CMP[">="] = (GE, VGE)
_MIRROR = {"=": "=", "!=": "!=", "<": ">", "<=": ">=", ">": "<", ">=": "<="}
_ARITH = {"+": ADD, "-": SUB, "*": MUL, "/": DIV}
_CALLS = {"min": MIN, "max": MAX, "floor": FLOOR, "ceil": CEIL, "pow": POW, "mod": MOD}
_CALLS["log"] = LOG


# --------------------------------------------------------------------------------------
# Constants and expressions
# --------------------------------------------------------------------------------------


class _Compiler:
    """Folds constants and emits stack code for expressions over the variables."""

    def __init__(self, where: str, variables: dict[str, tuple[int, str]]):
        self.where = where
        self.variables = variables  # name -> (index, "int" | "bool")
        self.constants: dict[str, tuple[Value, str]] = {}  # name -> (value, type)
        self.op: list[int] = []
        self.a: list[int] = []
        self.b: list[float] = []

    def error(self, line: int, message: str) -> ModelError:
        return ModelError(f"{self.where}: line {line}: {message}")

    # constant folding ---------------------------------------------------------------
    def fold(self, e: Expr, line: int) -> tuple[Value, str] | None:
        """(value, type) when ``e`` has no variables, else None."""
        tag = e[0]
        if tag == "num":
            return (e[1], "int" if isinstance(e[1], int) else "double")
        if tag == "bool":
            return (e[1], "bool")
        if tag == "id":
            if e[1] in self.constants:
                return self.constants[e[1]]
            if e[1] in self.variables:
                return None
            raise self.error(line, f"undefined identifier {e[1]!r}")
        folded = [self.fold(x, line) for x in _children(e)]
        parts = [f for f in folded if f is not None]
        if len(parts) < len(folded):
            return None
        return _apply(e, parts, lambda m: self.error(line, m))

    def typeof(self, e: Expr, line: int) -> str:
        tag = e[0]
        if tag == "num":
            return "int" if isinstance(e[1], int) else "double"
        if tag == "bool":
            return "bool"
        if tag == "id":
            if e[1] in self.constants:
                return self.constants[e[1]][1]
            if e[1] in self.variables:
                return self.variables[e[1]][1]
            raise self.error(line, f"undefined identifier {e[1]!r}")
        kids = [self.typeof(x, line) for x in _children(e)]
        return _result_type(e, kids, lambda m: self.error(line, m))

    # code -----------------------------------------------------------------------------
    def emit(self, op: int, a: int = 0, b: float = 0.0) -> int:
        self.op.append(op)
        self.a.append(a)
        self.b.append(b)
        return len(self.op) - 1

    def compile(self, e: Expr, line: int, want: str | None = None) -> tuple[int, int, str]:
        """Emit ``e``; return its code span and its type (checked against ``want``)."""
        t = self.typeof(e, line)
        if want == "bool" and t != "bool":
            raise self.error(line, f"expected a boolean expression, got {t}")
        if want == "number" and t == "bool":
            raise self.error(line, "expected a number, got a boolean expression")
        start = len(self.op)
        self._code(e, line)
        return start, len(self.op), t

    def _code(self, e: Expr, line: int) -> None:
        folded = self.fold(e, line)
        if folded is not None:
            self.emit(CONST, 0, float(folded[0]))
            return
        tag = e[0]
        if tag == "id":
            self.emit(VAR, self.variables[e[1]][0])
        elif tag == "un":
            self._code(e[2], line)
            self.emit(NOT if e[1] == "!" else NEG)
        elif tag == "bin":
            op, x, y = e[1], e[2], e[3]
            if op in ("&", "|"):
                self._code(x, line)
                jump = self.emit(JF_KEEP if op == "&" else JT_KEEP)
                self._code(y, line)
                self.a[jump] = len(self.op)
            elif op in _CMP:
                fx, fy = self.fold(x, line), self.fold(y, line)
                if x[0] == "id" and fy is not None:
                    self.emit(_CMP[op][1], self.variables[x[1]][0], float(fy[0]))
                elif y[0] == "id" and fx is not None:
                    self.emit(_CMP[_MIRROR[op]][1], self.variables[y[1]][0], float(fx[0]))
                else:
                    self._code(x, line)
                    self._code(y, line)
                    self.emit(_CMP[op][0])
            else:
                self._code(x, line)
                self._code(y, line)
                self.emit({**_ARITH, "=>": IMPLIES, "<=>": IFF}[op])
        elif tag == "ite":
            self._code(e[1], line)
            jf = self.emit(JF_POP)
            self._code(e[2], line)
            jmp = self.emit(JMP)
            self.a[jf] = len(self.op)
            self._code(e[3], line)
            self.a[jmp] = len(self.op)
        else:  # call
            name, args = e[1], e[2]
            for x in args:
                self._code(x, line)
            if name in ("min", "max"):
                for _ in range(len(args) - 1):
                    self.emit(_CALLS[name])
            else:
                self.emit(_CALLS[name])


def _children(e: Expr) -> tuple:
    tag = e[0]
    if tag == "un":
        return (e[2],)
    if tag == "bin":
        return (e[2], e[3])
    if tag == "ite":
        return e[1:]
    return e[2]


_ARITY = {"floor": 1, "ceil": 1, "pow": 2, "mod": 2, "log": 2}


def _result_type(e: Expr, kids: list[str], error) -> str:
    tag = e[0]
    num = {"int", "double"}
    if tag == "un":
        if e[1] == "!":
            if kids[0] != "bool":
                raise error("'!' needs a boolean")
            return "bool"
        if kids[0] == "bool":
            raise error("'-' needs a number")
        return kids[0]
    if tag == "bin":
        op = e[1]
        if op in ("&", "|", "=>", "<=>"):
            if kids != ["bool", "bool"]:
                raise error(f"'{op}' needs booleans")
            return "bool"
        if op in ("=", "!="):
            if (kids[0] == "bool") != (kids[1] == "bool"):
                raise error(f"'{op}' compares a boolean with a number")
            return "bool"
        if not set(kids) <= num:
            raise error(f"'{op}' needs numbers")
        if op in _CMP:
            return "bool"
        if op == "/":
            return "double"
        return "int" if kids == ["int", "int"] else "double"
    if tag == "ite":
        if kids[0] != "bool":
            raise error("the condition of '?:' must be boolean")
        if (kids[1] == "bool") != (kids[2] == "bool"):
            raise error("the branches of '?:' have different types")
        return kids[1] if kids[1] == kids[2] else "double"
    name = e[1]
    if name in _ARITY and len(kids) != _ARITY[name] or name in ("min", "max") and len(kids) < 2:
        raise error(f"wrong number of arguments to {name}")
    if not set(kids) <= num:
        raise error(f"{name} needs numbers")
    if name in ("floor", "ceil"):
        return "int"
    if name == "log":
        return "double"
    return "int" if set(kids) == {"int"} else "double"


def _apply(e: Expr, parts: list[tuple[Value, str]], error) -> tuple[Value, str]:
    """Evaluate a constant expression (PRISM's semantics, Python numbers)."""
    t = _result_type(e, [p[1] for p in parts], error)
    v = [p[0] for p in parts]
    tag = e[0]
    if tag == "un":
        return ((not v[0]) if e[1] == "!" else -v[0], t)
    if tag == "ite":
        return (v[1] if v[0] else v[2], t)
    if tag == "bin":
        op, x, y = e[1], v[0], v[1]
        if op == "/":
            if y == 0:
                raise error("division by zero")
            out = x / y
        else:
            out = {
                "+": lambda: x + y,
                "-": lambda: x - y,
                "*": lambda: x * y,
                "&": lambda: bool(x and y),
                "|": lambda: bool(x or y),
                "=>": lambda: bool((not x) or y),
                "<=>": lambda: bool(x) == bool(y),
                "=": lambda: x == y,
                "!=": lambda: x != y,
                "<": lambda: x < y,
                "<=": lambda: x <= y,
                ">": lambda: x > y,
                ">=": lambda: x >= y,
            }[op]()
        return (out, t)
    name = e[1]
    if name == "min":
        out = min(v)
    elif name == "max":
        out = max(v)
    elif name == "floor":
        out = math.floor(v[0])
    elif name == "ceil":
        out = math.ceil(v[0])
    elif name == "pow":
        out = v[0] ** v[1] if t == "int" and v[1] >= 0 else float(v[0]) ** float(v[1])
    elif name == "mod":
        if v[1] == 0:
            raise error("mod by zero")
        out = math.fmod(v[0], v[1]) if t == "double" else int(math.fmod(v[0], v[1]))
    else:
        out = math.log(v[0]) / math.log(v[1])
    if t == "int":
        out = int(out)
    elif t == "double":
        out = float(out)
    return (out, t)


def _constant_values(program: PrismProgram, given: dict[str, Expr], where: str) -> _Compiler:
    comp = _Compiler(where, {})
    decls = {c.name: c for c in program.constants}
    missing = [c.name for c in program.constants if c.value is None and c.name not in given]
    if missing:
        raise MissingConstantsError(where, missing)
    for c in program.constants:  # in order: a constant may use the ones before it
        expr = given.get(c.name, c.value)
        assert expr is not None
        folded = comp.fold(expr, c.line)
        if folded is None:
            raise comp.error(c.line, f"constant {c.name!r} depends on a variable")
        value, t = folded
        if c.type == "int":
            # A real value is taken when it is a whole number (``Goal/2``), as Storm does.
            if t == "bool" or value != math.floor(value):
                raise PrismUnsupported(f"int constant {c.name} = {value!r}")
            value = int(value)
        elif c.type == "double":
            if t == "bool":
                raise comp.error(c.line, f"constant {c.name!r} is a double, not a boolean")
            value = float(value)
        elif t != "bool":
            raise comp.error(c.line, f"constant {c.name!r} is a bool")
        comp.constants[c.name] = (value, c.type)
    del decls
    return comp


# --------------------------------------------------------------------------------------
# The compiled program
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Layout:
    names: tuple[str, ...]
    kinds: tuple[str, ...]  # "int" | "bool"
    low: np.ndarray  # int64
    high: np.ndarray
    offset: np.ndarray
    mask: np.ndarray


def _compile(program: PrismProgram, given: dict[str, Expr], where: str):
    comp = _constant_values(program, given, where)
    decls = list(program.globals) + [v for m in program.modules for v in m.variables]
    owner: dict[str, str | None] = {v.name: None for v in program.globals}
    for m in program.modules:
        for v in m.variables:
            if v.name in owner:
                raise PrismUnsupported(f"variable {v.name} declared twice")
            owner[v.name] = m.name
    names, kinds, low, high, init = [], [], [], [], []
    for v in decls:
        if v.name in comp.constants:
            raise PrismUnsupported(f"variable {v.name} has a constant's name")
        if v.type == "bool":
            lo, hi = 0, 1
            start = False
            if v.init is not None:
                f = comp.fold(v.init, v.line)
                if f is None or f[1] != "bool":
                    raise PrismUnsupported(f"initial value of {v.name}")
                start = bool(f[0])
            value = int(start)
        else:
            if v.low is None or v.high is None:
                raise PrismUnsupported(f"range of {v.name}")
            fl, fh = comp.fold(v.low, v.line), comp.fold(v.high, v.line)
            if fl is None or fh is None or fl[1] != "int" or fh[1] != "int":
                raise PrismUnsupported(f"range of {v.name}")
            lo, hi = int(fl[0]), int(fh[0])
            if hi < lo:
                raise comp.error(v.line, f"variable {v.name!r} has an empty range [{lo}..{hi}]")
            value = lo
            if v.init is not None:
                f = comp.fold(v.init, v.line)
                if f is None or f[1] != "int":
                    raise PrismUnsupported(f"initial value of {v.name}")  # Storm explains
                value = int(f[0])
            if not lo <= value <= hi:
                raise comp.error(
                    v.line, f"{v.name} starts at {value}, outside its range [{lo}..{hi}]"
                )
        names.append(v.name)
        kinds.append(v.type)
        low.append(lo)
        high.append(hi)
        init.append(value)
    bits = [(h - lo).bit_length() for lo, h in zip(low, high)]
    offsets = np.concatenate([[0], np.cumsum(bits)]).astype(np.int64)
    if offsets[-1] > 63:
        raise PrismUnsupported(f"{offsets[-1]} bits of state (at most 63)")
    layout = _Layout(
        tuple(names),
        tuple(kinds),
        np.array(low, dtype=np.int64),
        np.array(high, dtype=np.int64),
        offsets[:-1].copy(),
        (np.int64(1) << np.array(bits, dtype=np.int64)) - 1,
    )
    init_key = int(sum((v - lo) << int(o) for v, lo, o in zip(init, low, layout.offset)))
    comp.variables = {n: (i, k) for i, (n, k) in enumerate(zip(names, kinds))}

    # actions in order of first appearance; module alphabets
    actions: list[str] = []
    for m in program.modules:
        for c in m.commands:
            if c.action is not None and c.action not in actions:
                actions.append(c.action)
    action_id = {a: i + 1 for i, a in enumerate(actions)}

    commands = []  # (module index, action id, Command)
    guard, upd_ptr, upd_prob, asg_ptr, asg_var, asg_code = [], [0], [], [0], [], []
    pre_ptr, pre_var, pre_bound, guard_full, cmd_bounds = [0], [], [], [], []
    asg_kind, asg_src, asg_const = [], [], []
    writes: dict[tuple[int, str], set[int]] = {}
    for mi, m in enumerate(program.modules):
        for c in m.commands:
            g0, g1, _ = comp.compile(c.guard, c.line, "bool")
            guard.append((g0, g1))
            bounds, complete = _intervals(comp, c.guard, c.line)
            for v, lo, hi, ex in bounds:
                pre_var.append(v)
                pre_bound.append((lo, hi, ex))
            pre_ptr.append(len(pre_var))
            guard_full.append(complete)
            cmd_bounds.append({v: (lo, hi, ex) for v, lo, hi, ex in bounds})
            for prob, assigns in c.updates:
                p0, p1, _ = comp.compile(prob, c.line, "number")
                upd_prob.append((p0, p1))
                seen = set()
                for var, e in assigns:
                    if var not in comp.variables:
                        raise comp.error(c.line, f"assignment to unknown variable {var!r}")
                    if var in seen:
                        raise comp.error(c.line, f"{var!r} is assigned twice in one update")
                    seen.add(var)
                    if owner[var] not in (None, m.name):
                        raise PrismUnsupported(f"module {m.name} writes {var} of {owner[var]}")
                    if owner[var] is None and c.action is not None:
                        writes.setdefault((action_id[c.action], var), set()).add(mi)
                    index, kind = comp.variables[var]
                    e0, e1, t = comp.compile(e, c.line, "bool" if kind == "bool" else "number")
                    if kind == "int" and t != "int":
                        raise PrismUnsupported(f"line {c.line}: {t} value assigned to int {var}")
                    asg_var.append(index)
                    asg_code.append((e0, e1))
                    kind_, v_, c_ = _shape(comp, e, c.line)
                    asg_kind.append(kind_)
                    asg_src.append(v_)
                    asg_const.append(c_)
                asg_ptr.append(len(asg_var))
            upd_ptr.append(len(upd_prob))
            commands.append((mi, 0 if c.action is None else action_id[c.action], c))
    for (_, var), modules in writes.items():
        if len(modules) > 1:
            raise PrismUnsupported(f"global {var} written by synchronising modules")

    # Groups, as Storm orders a state's choices: first each module's local commands
    # (unlabelled, or with an action no other module has), then per synchronising action
    # the commands of each module that has it.
    users: dict[int, set[int]] = {}
    for mod, act, _ in commands:
        users.setdefault(act, set()).add(mod)
    local = [act == 0 or len(users[act]) == 1 for _, act, _ in commands]
    group_ptr, group_cmds, action_group_ptr = [0], [], [0]
    for a in range(len(actions) + 1):
        for mi in range(len(program.modules)):
            mine = [
                k
                for k, (m, act, _) in enumerate(commands)
                if m == mi and (local[k] if a == 0 else act == a and not local[k])
            ]
            if mine:
                group_cmds.extend(mine)
                group_ptr.append(len(group_cmds))
        action_group_ptr.append(len(group_ptr) - 1)
    buckets = _buckets(group_ptr, group_cmds, cmd_bounds, low, high)

    labels = []
    for lab in program.labels:
        labels.append(comp.compile(lab.expr, lab.line, "bool")[:2])

    code = (
        np.array(comp.op, dtype=np.int32),
        np.array(comp.a, dtype=np.int64),
        np.array(comp.b, dtype=np.float64),
    )
    tables = (
        np.array(guard, dtype=np.int64).reshape(-1, 2),
        np.array(upd_ptr, dtype=np.int64),
        np.array(upd_prob, dtype=np.int64).reshape(-1, 2),
        np.array(asg_ptr, dtype=np.int64),
        np.array(asg_var, dtype=np.int64),
        np.array(asg_code, dtype=np.int64).reshape(-1, 2),
        np.array(group_ptr, dtype=np.int64),
        np.array(group_cmds, dtype=np.int64),
        np.array(action_group_ptr, dtype=np.int64),
        np.array(pre_ptr, dtype=np.int64),
        np.array(pre_var, dtype=np.int64),
        np.array(pre_bound, dtype=np.float64).reshape(-1, 3),
        np.array([act for _, act, _ in commands], dtype=np.int32),
        np.array(guard_full, dtype=np.bool_),
        np.array(asg_kind, dtype=np.int64),
        np.array(asg_src, dtype=np.int64),
        np.array(asg_const, dtype=np.float64).reshape(-1, 2),
        *buckets,
    )
    return layout, init_key, code, tables, actions, commands, labels


def _intervals(comp: _Compiler, guard: Expr, line: int):
    """The guard's top-level conjuncts that bound one variable by constants, as
    ``(variable, low, high, excluded)`` (``excluded``: one value inside the bounds that
    fails, or NaN; the kernel tests these before running the guard's code; the tightest
    first), and whether they are the whole guard (then its code need not run)."""
    complete = True
    conjuncts, todo = [], [guard]
    while todo:
        e = todo.pop()
        if e[0] == "bin" and e[1] == "&":
            todo += [e[3], e[2]]
        else:
            conjuncts.append(e)
    bounds: dict[int, list[float]] = {}
    for e in conjuncts:
        atom = _atom(comp, e, line)
        if atom is None:
            complete = complete and comp.fold(e, line) == (True, "bool")
            continue
        v, lo, hi, ex = atom
        old = bounds.setdefault(v, [-math.inf, math.inf, math.nan])
        old[0], old[1] = max(old[0], lo), min(old[1], hi)
        if not math.isnan(ex):
            if math.isnan(old[2]) or old[2] == ex:
                old[2] = ex
            else:
                complete = False  # a second excluded value: the guard's code checks it
    out = []
    for v, (lo, hi, ex) in bounds.items():
        if not lo <= ex <= hi:
            ex = math.nan
        out.append((v, lo, hi, ex))
    return sorted(out, key=lambda t: t[2] - t[1]), complete


_NEGATED = {"=": "!=", "!=": "=", "<": ">=", "<=": ">", ">": "<=", ">=": "<"}


def _atom(comp: _Compiler, e: Expr, line: int, negate: bool = False):
    """``(variable, low, high, excluded)`` when ``e`` holds exactly for one variable's
    values in that set (``x``, ``!x``, ``x < c`` and the other comparisons with a
    constant, their negations, a disjunction of adjacent ranges of one variable)."""
    if e[0] == "un" and e[1] == "!":
        return _atom(comp, e[2], line, not negate)
    if e[0] == "id" and e[1] in comp.variables and comp.variables[e[1]][1] == "bool":
        value = 0.0 if negate else 1.0
        return comp.variables[e[1]][0], value, value, math.nan
    if e[0] == "bin" and e[1] == "|" and not negate:
        a, b = _atom(comp, e[2], line), _atom(comp, e[3], line)
        if a is None or b is None or a[0] != b[0] or not math.isnan(a[3]) or not math.isnan(b[3]):
            return None
        if max(a[1], b[1]) > min(a[2], b[2]) + 1:
            return None  # a gap between the ranges
        return a[0], min(a[1], b[1]), max(a[2], b[2]), math.nan
    if e[0] != "bin" or e[1] not in _MIRROR:
        return None
    op, x, y = e[1], e[2], e[3]
    fx, fy = comp.fold(x, line), comp.fold(y, line)
    if x[0] == "id" and x[1] in comp.variables and fy is not None and fy[1] != "bool":
        v, c = comp.variables[x[1]][0], float(fy[0])
    elif y[0] == "id" and y[1] in comp.variables and fx is not None and fx[1] != "bool":
        v, c, op = comp.variables[y[1]][0], float(fx[0]), _MIRROR[op]
    else:
        return None
    if negate:
        op = _NEGATED[op]
    inf, nan = math.inf, math.nan
    lo, hi, ex = {
        "=": (c, c, nan),
        "!=": (-inf, inf, c),
        "<": (-inf, math.ceil(c) - 1.0, nan),
        "<=": (-inf, math.floor(c), nan),
        ">": (math.floor(c) + 1.0, inf, nan),
        ">=": (math.ceil(c), inf, nan),
    }[op]
    return v, lo, hi, ex


def _buckets(group_ptr, group_cmds, cmd_bounds, low, high, max_values=4096):
    """Per group of commands, a selector variable and, per value of it, the group's
    commands whose bounds admit that value (in command order): the kernel looks only at
    those. The selector is the variable whose bounds exclude the most (command, value)
    pairs; a group without one has a single bucket."""
    selector, base, ptr, cmds = [], [], [0], []
    for g in range(len(group_ptr) - 1):
        mine = group_cmds[group_ptr[g] : group_ptr[g + 1]]
        best, best_score = -1, 0
        for v in sorted(set().union(*(cmd_bounds[k].keys() for k in mine))):
            size = high[v] - low[v] + 1
            if size > max_values:
                continue
            score = 0
            for k in mine:
                if v in cmd_bounds[k]:
                    lo, hi, ex = cmd_bounds[k][v]
                    admitted = max(0, min(hi, high[v]) - max(lo, low[v]) + 1)
                    score += size - admitted + (not math.isnan(ex))
            if score > best_score:
                best, best_score = v, score
        selector.append(best)
        base.append(len(ptr) - 1)
        for value in range(low[best], high[best] + 1) if best >= 0 else [0]:
            for k in mine:
                bound = cmd_bounds[k].get(best)
                admits = bound is None or (bound[0] <= value <= bound[1] and value != bound[2])
                if best < 0 or admits:
                    cmds.append(k)
            ptr.append(len(cmds))
    return (
        np.array(selector, dtype=np.int64),
        np.array(base, dtype=np.int64),
        np.array(ptr, dtype=np.int64),
        np.array(cmds, dtype=np.int64),
    )


# Shapes of assigned expressions the kernel computes without running code.
SHAPE_CODE, SHAPE_CONST, SHAPE_SHIFT, SHAPE_MIN, SHAPE_MAX = 0, 1, 2, 3, 4


def _shape(comp: _Compiler, e: Expr, line: int) -> tuple[int, int, tuple[float, float]]:
    """``(shape, variable, constants)`` of an assigned value: a constant c, ``x + c``,
    ``min(x + c, d)``, ``max(x + c, d)``; otherwise SHAPE_CODE (its code runs)."""
    folded = comp.fold(e, line)
    if folded is not None:
        return SHAPE_CONST, 0, (float(folded[0]), 0.0)
    shifted = _shifted(comp, e, line)
    if shifted is not None:
        return SHAPE_SHIFT, shifted[0], (shifted[1], 0.0)
    if e[0] == "call" and e[1] in ("min", "max") and len(e[2]) == 2:
        for x, y in (e[2], e[2][::-1]):
            sx, fy = _shifted(comp, x, line), comp.fold(y, line)
            if sx is not None and fy is not None:
                shape = SHAPE_MIN if e[1] == "min" else SHAPE_MAX
                return shape, sx[0], (sx[1], float(fy[0]))
    return SHAPE_CODE, 0, (0.0, 0.0)


def _shifted(comp: _Compiler, e: Expr, line: int) -> tuple[int, float] | None:
    """``(variable, c)`` when ``e`` is ``x``, ``x + c``, ``c + x`` or ``x - c``."""
    if e[0] == "id" and e[1] in comp.variables:
        return comp.variables[e[1]][0], 0.0
    if e[0] == "bin" and e[1] in ("+", "-"):
        x, y = e[2], e[3]
        fy = comp.fold(y, line)
        if x[0] == "id" and x[1] in comp.variables and fy is not None and fy[1] != "bool":
            return comp.variables[x[1]][0], float(fy[0]) * (1 if e[1] == "+" else -1)
        fx = comp.fold(x, line)
        if e[1] == "+" and y[0] == "id" and y[1] in comp.variables and fx is not None:
            if fx[1] != "bool":
                return comp.variables[y[1]][0], float(fx[0])
    return None


# --------------------------------------------------------------------------------------
# Kernels
# --------------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def _compare(k: int, x: float, y: float) -> bool:
    """``x`` against ``y`` by the ``k``-th comparison of ``=, !=, <, <=, >, >=`` (the
    order of both opcode families)."""
    if k == 0:
        return x == y
    if k == 1:
        return x != y
    if k == 2:
        return x < y
    if k == 3:
        return x <= y
    if k == 4:
        return x > y
    return x >= y


@njit(cache=True)
def _eval(op, ca, cb, start, end, vals, stack):
    sp = 0
    pc = start
    while pc < end:
        o = op[pc]
        if o == VEQ:
            stack[sp] = 1.0 if vals[ca[pc]] == cb[pc] else 0.0
            sp += 1
        elif o == JF_KEEP:
            if stack[sp - 1] == 0.0:
                pc = ca[pc]
                continue
            sp -= 1
        elif o == CONST:
            stack[sp] = cb[pc]
            sp += 1
        elif o == VAR:
            stack[sp] = vals[ca[pc]]
            sp += 1
        elif o == JT_KEEP:
            if stack[sp - 1] != 0.0:
                pc = ca[pc]
                continue
            sp -= 1
        elif o <= VGE:
            stack[sp] = 1.0 if _compare(o - VEQ, vals[ca[pc]], cb[pc]) else 0.0
            sp += 1
        elif o <= GE:
            sp -= 1
            stack[sp - 1] = 1.0 if _compare(o - EQ, stack[sp - 1], stack[sp]) else 0.0
        elif o == ADD:
            sp -= 1
            stack[sp - 1] += stack[sp]
        elif o == SUB:
            sp -= 1
            stack[sp - 1] -= stack[sp]
        elif o == MUL:
            sp -= 1
            stack[sp - 1] *= stack[sp]
        elif o == DIV:
            sp -= 1
            stack[sp - 1] /= stack[sp]
        elif o == NEG:
            stack[sp - 1] = -stack[sp - 1]
        elif o == NOT:
            stack[sp - 1] = 1.0 if stack[sp - 1] == 0.0 else 0.0
        elif o == JF_POP:
            sp -= 1
            if stack[sp] == 0.0:
                pc = ca[pc]
                continue
        elif o == JMP:
            pc = ca[pc]
            continue
        elif o == MIN:
            sp -= 1
            stack[sp - 1] = min(stack[sp - 1], stack[sp])
        elif o == MAX:
            sp -= 1
            stack[sp - 1] = max(stack[sp - 1], stack[sp])
        elif o == FLOOR:
            stack[sp - 1] = math.floor(stack[sp - 1])
        elif o == CEIL:
            stack[sp - 1] = math.ceil(stack[sp - 1])
        elif o == POW:
            sp -= 1
            stack[sp - 1] = stack[sp - 1] ** stack[sp]
        elif o == MOD:
            sp -= 1
            x = stack[sp - 1]
            y = stack[sp]
            stack[sp - 1] = x - math.trunc(x / y) * y
        elif o == LOG:
            sp -= 1
            stack[sp - 1] = math.log(stack[sp - 1]) / math.log(stack[sp])
        elif o == IFF:
            sp -= 1
            stack[sp - 1] = 1.0 if (stack[sp - 1] != 0.0) == (stack[sp] != 0.0) else 0.0
        elif o == IMPLIES:
            sp -= 1
            stack[sp - 1] = 1.0 if (stack[sp - 1] == 0.0) or (stack[sp] != 0.0) else 0.0
        pc += 1
    return stack[0]


@njit(cache=True, inline="always")
def _slot(key, cap_mask):
    h = key ^ ((key >> 33) & 0x7FFFFFFF)  # the finaliser of splitmix64 (logical shifts)
    h *= np.int64(-49064778989728563)
    h ^= (h >> 33) & 0x7FFFFFFF
    h *= np.int64(-4265267296055464877)
    h ^= (h >> 33) & 0x7FFFFFFF
    return h & cap_mask


NEED_ROOM = 10  # _explore_chunk's status when a buffer is full (st[4] says which)
ROOM_STATES, ROOM_ROWS, ROOM_CHOICES, ROOM_TRANS = 0, 1, 2, 3


@njit(cache=True)
def _suspend(st, state, n_states, first_choice, trans_ptr, which):
    """Stop before ``state``'s choices (they are made again on the next call)."""
    st[0] = state
    st[1] = n_states
    st[2] = first_choice
    st[3] = trans_ptr[first_choice]
    st[4] = which
    return NEED_ROOM


@njit(cache=True)
def _explore_chunk(
    st,
    keys,
    table,
    choice_ptr,
    choice_action,
    trans_ptr,
    trans_next,
    trans_prob,
    deadlock,
    info,
    low,
    high,
    offset,
    mask,
    op,
    ca,
    cb,
    guard,
    upd_ptr,
    upd_prob,
    asg_ptr,
    asg_var,
    asg_code,
    group_ptr,
    group_cmds,
    action_group_ptr,
    pre_ptr,
    pre_var,
    pre_bound,
    cmd_action,
    guard_full,
    asg_kind,
    asg_src,
    asg_const,
    selector,
    bucket_base,
    bucket_ptr,
    bucket_cmds,
    dtmc,
):
    """Breadth-first exploration from ``st = [state, states, choices, transitions, _]``
    into the given buffers, which it never reallocates (so that no array needs reference
    counting in its loops): it returns NEED_ROOM, with ``st`` where to resume, when one is
    full, 0 when done, or an error status with ``info`` (1: out of range [cmd, var,
    state, value]; 2: sum of probabilities [cmd, state, sum]; 3: negative probability
    [cmd, state, value]; 4: a dtmc state mixing several labels [state])."""
    V = len(low)
    G = len(group_ptr) - 1
    A = len(action_group_ptr) - 1
    stack = np.empty(len(op) + 2, dtype=np.float64)
    vals = np.empty(V, dtype=np.float64)
    cap = len(table) // 2
    state = st[0]
    n_states = st[1]
    n_choices = st[2]
    n_trans = st[3]

    enabled = np.empty(len(group_cmds) + 1, dtype=np.int64)
    en_ptr = np.zeros(G + 1, dtype=np.int64)
    combo = np.zeros(G + 1, dtype=np.int64)  # chosen command per group of an action
    combo_cmd = np.zeros(G + 1, dtype=np.int64)
    branch = np.zeros(G + 1, dtype=np.int64)
    nc = len(guard)
    prob_start = np.zeros(nc, dtype=np.int64)  # this state's update probabilities
    probs = np.empty(len(upd_prob) + 1, dtype=np.float64)
    prob_state = np.full(nc, -1, dtype=np.int64)

    while state < n_states:
        first_choice = n_choices
        if state + 2 > len(choice_ptr) or state + 1 > len(deadlock):
            return _suspend(st, state, n_states, first_choice, trans_ptr, ROOM_ROWS)
        key = keys[state]
        for v in range(V):
            vals[v] = low[v] + ((key >> offset[v]) & mask[v])
        # enabled commands, group by group
        n_en = 0
        for g in range(G):
            en_ptr[g] = n_en
            b = bucket_base[g]
            if selector[g] >= 0:
                b += np.int64(vals[selector[g]]) - low[selector[g]]
            for k in range(bucket_ptr[b], bucket_ptr[b + 1]):
                c = bucket_cmds[k]
                ok = True
                for q in range(pre_ptr[c], pre_ptr[c + 1]):
                    x = vals[pre_var[q]]
                    if x < pre_bound[q, 0] or x > pre_bound[q, 1] or x == pre_bound[q, 2]:
                        ok = False
                        break
                if ok and (
                    guard_full[c] or _eval(op, ca, cb, guard[c, 0], guard[c, 1], vals, stack) != 0.0
                ):
                    enabled[n_en] = c
                    n_en += 1
        en_ptr[G] = n_en

        for a in range(A):
            g0 = action_group_ptr[a]
            g1 = action_group_ptr[a + 1]
            if g0 == g1:
                continue
            if a == 0:
                total = en_ptr[g1] - en_ptr[g0]  # unlabelled: each enabled command alone
            else:
                total = 1
                for g in range(g0, g1):
                    total *= en_ptr[g + 1] - en_ptr[g]
            if total == 0:
                continue
            k_groups = 1 if a == 0 else g1 - g0
            for i in range(k_groups):
                combo[i] = 0
            for t in range(total):
                # the commands of this choice
                if a == 0:
                    combo_cmd[0] = enabled[en_ptr[g0] + t]
                else:
                    for i in range(k_groups):
                        combo_cmd[i] = enabled[en_ptr[g0 + i] + combo[i]]
                # their update probabilities (once per state and command)
                for i in range(k_groups):
                    c = combo_cmd[i]
                    if prob_state[c] != state:
                        prob_state[c] = state
                        prob_start[c] = upd_ptr[c]
                        s = 0.0
                        for u in range(upd_ptr[c], upd_ptr[c + 1]):
                            if upd_prob[u, 1] - upd_prob[u, 0] == 1 and op[upd_prob[u, 0]] == CONST:
                                p = cb[upd_prob[u, 0]]
                            else:
                                p = _eval(op, ca, cb, upd_prob[u, 0], upd_prob[u, 1], vals, stack)
                            if p < 0.0:
                                info[0] = c
                                info[1] = state
                                info[2] = p
                                return 3
                            probs[u] = p
                            s += p
                        if abs(s - 1.0) > 1e-6:
                            info[0] = c
                            info[1] = state
                            info[2] = s
                            return 2
                # the product of their updates
                if n_choices + 2 > len(choice_action) or n_choices + 2 >= len(trans_ptr):
                    return _suspend(st, state, n_states, first_choice, trans_ptr, ROOM_CHOICES)
                choice_action[n_choices] = cmd_action[combo_cmd[0]] if a == 0 else a
                row_start = n_trans
                for i in range(k_groups):
                    branch[i] = upd_ptr[combo_cmd[i]]
                while True:
                    p = 1.0
                    for i in range(k_groups):
                        p *= probs[branch[i]]
                    if p != 0.0:
                        nk = key
                        for i in range(k_groups):
                            u = branch[i]
                            for j in range(asg_ptr[u], asg_ptr[u + 1]):
                                v = asg_var[j]
                                kind = asg_kind[j]
                                if kind == SHAPE_CONST:
                                    x = asg_const[j, 0]
                                elif kind == SHAPE_CODE:
                                    x = _eval(
                                        op, ca, cb, asg_code[j, 0], asg_code[j, 1], vals, stack
                                    )
                                else:
                                    x = vals[asg_src[j]] + asg_const[j, 0]
                                    if kind == SHAPE_MIN:
                                        x = min(x, asg_const[j, 1])
                                    elif kind == SHAPE_MAX:
                                        x = max(x, asg_const[j, 1])
                                if x < low[v] or x > high[v] or x != math.floor(x):
                                    info[0] = combo_cmd[i]
                                    info[1] = v
                                    info[2] = state
                                    info[3] = x
                                    return 1
                                nk = (nk & ~(mask[v] << offset[v])) | (
                                    (np.int64(x) - low[v]) << offset[v]
                                )
                        # the successor's number
                        slot = _slot(nk, cap - 1)
                        while table[2 * slot] != -1 and table[2 * slot] != nk:
                            slot = (slot + 1) & (cap - 1)
                        if table[2 * slot] == nk:
                            target = table[2 * slot + 1]
                        else:
                            if n_states + 1 > len(keys) or 2 * (n_states + 1) > cap:
                                return _suspend(
                                    st, state, n_states, first_choice, trans_ptr, ROOM_STATES
                                )
                            target = n_states
                            table[2 * slot] = nk
                            table[2 * slot + 1] = target
                            keys[n_states] = nk
                            n_states += 1
                        # merge into the row (kept sorted by target)
                        pos = row_start
                        while pos < n_trans and trans_next[pos] < target:
                            pos += 1
                        if pos < n_trans and trans_next[pos] == target:
                            trans_prob[pos] += p
                        else:
                            if n_trans + 1 > len(trans_next):
                                return _suspend(
                                    st, state, n_states, first_choice, trans_ptr, ROOM_TRANS
                                )
                            for q in range(n_trans, pos, -1):
                                trans_next[q] = trans_next[q - 1]
                                trans_prob[q] = trans_prob[q - 1]
                            trans_next[pos] = target
                            trans_prob[pos] = p
                            n_trans += 1
                    # next combination of updates, the last command fastest
                    i = k_groups - 1
                    while i >= 0:
                        branch[i] += 1
                        if branch[i] < upd_ptr[combo_cmd[i] + 1]:
                            break
                        branch[i] = upd_ptr[combo_cmd[i]]
                        i -= 1
                    if i < 0:
                        break
                n_choices += 1
                trans_ptr[n_choices] = n_trans
                # next combination of commands, the last module fastest
                if a != 0:
                    i = k_groups - 1
                    while i >= 0:
                        combo[i] += 1
                        if combo[i] < en_ptr[g0 + i + 1] - en_ptr[g0 + i]:
                            break
                        combo[i] = 0
                        i -= 1

        if n_choices == first_choice:  # deadlock: a self-loop
            if n_choices + 2 > len(choice_action) or n_choices + 2 >= len(trans_ptr):
                return _suspend(st, state, n_states, first_choice, trans_ptr, ROOM_CHOICES)
            if n_trans + 1 > len(trans_next):
                return _suspend(st, state, n_states, first_choice, trans_ptr, ROOM_TRANS)
            deadlock[state] = True
            choice_action[n_choices] = 0
            trans_next[n_trans] = state
            trans_prob[n_trans] = 1.0
            n_trans += 1
            n_choices += 1
            trans_ptr[n_choices] = n_trans
        elif dtmc and n_choices - first_choice > 1:
            n_trans, merged = _mix(
                first_choice, n_choices, choice_action, trans_ptr, trans_next, trans_prob
            )
            if merged < 0:
                info[0] = state
                return 4
            n_choices = first_choice + 1
            choice_action[first_choice] = merged
            trans_ptr[n_choices] = n_trans
        choice_ptr[state + 1] = n_choices
        state += 1

    st[0] = state
    st[1] = n_states
    st[2] = n_choices
    st[3] = n_trans
    return 0


@njit(cache=True)
def _rehash(keys, n_states, cap):
    """The hash table (key, state number interleaved) of the first n_states keys."""
    table = np.full(2 * cap, -1, dtype=np.int64)
    for q in range(n_states):
        sl = _slot(keys[q], cap - 1)
        while table[2 * sl] != -1:
            sl = (sl + 1) & (cap - 1)
        table[2 * sl] = keys[q]
        table[2 * sl + 1] = q
    return table


@njit(cache=True)
def _mix(c0, c1, choice_action, trans_ptr, trans_next, trans_prob):
    """Replace choices c0..c1-1 by their uniform mixture (one row at trans_ptr[c0]);
    return the new transition count and the mixture's action (-1 if labels differ)."""
    n = c1 - c0
    t0 = trans_ptr[c0]
    t1 = trans_ptr[c1]
    action = 0
    for c in range(c0, c1):
        a = choice_action[c]
        if a != 0:
            if action != 0 and action != a:
                return t1, -1
            action = a
    order = np.argsort(trans_next[t0:t1], kind="mergesort")
    nxt = trans_next[t0:t1][order].copy()
    prob = trans_prob[t0:t1][order].copy()
    out = t0
    for q in range(len(nxt)):
        if out > t0 and trans_next[out - 1] == nxt[q]:
            trans_prob[out - 1] += prob[q] / n
        else:
            trans_next[out] = nxt[q]
            trans_prob[out] = prob[q] / n
            out += 1
    return out, action


@njit(cache=True)
def _eval_states(keys, low, offset, mask, op, ca, cb, start, end):
    """One expression over all states (labels): a bool per state."""
    V = len(low)
    vals = np.empty(V, dtype=np.float64)
    stack = np.empty(end - start + 2, dtype=np.float64)
    out = np.empty(len(keys), dtype=np.bool_)
    for s in range(len(keys)):
        key = keys[s]
        for v in range(V):
            vals[v] = low[v] + ((key >> offset[v]) & mask[v])
        out[s] = _eval(op, ca, cb, start, end, vals, stack) != 0.0
    return out


# --------------------------------------------------------------------------------------
# Entry point
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Built:
    """An explored program: Storm's sparse arrays, in Storm's order."""

    keys: np.ndarray  # int64 state keys
    layout: _Layout
    choice_ptr: np.ndarray
    choice_action: np.ndarray  # 0: unlabelled, i: actions[i - 1]
    actions: tuple[str, ...]
    trans_ptr: np.ndarray
    trans_next: np.ndarray
    trans_prob: np.ndarray
    deadlock: np.ndarray  # bool per state
    labels: tuple[tuple[str, np.ndarray], ...]  # (name, bool per state)

    def column(self, v: int) -> np.ndarray:
        """Variable v's value in every state."""
        return _column(self.keys, self.layout, v)

    def state_names(self) -> list[str]:
        """``x=0,b=true`` per state (variables in Storm's order)."""
        return _state_names(self.keys, self.layout)

    def namer(self) -> Callable[[], list[str]]:
        """:meth:`state_names` for later, holding the state keys alone (not the rest of
        the exploration's arrays, which the model may not keep)."""
        return partial(_state_names, self.keys, self.layout)


def _column(keys: np.ndarray, layout: _Layout, v: int) -> np.ndarray:
    return layout.low[v] + ((keys >> layout.offset[v]) & layout.mask[v])


def _state_names(keys: np.ndarray, layout: _Layout) -> list[str]:
    parts = []
    for v, (name, kind) in enumerate(zip(layout.names, layout.kinds)):
        uniq, inverse = np.unique(_column(keys, layout, v), return_inverse=True)
        if kind == "bool":
            text = [f"{name}={'true' if u else 'false'}" for u in uniq]
        else:
            text = [f"{name}={int(u)}" for u in uniq]
        parts.append(np.array(text, dtype=object)[inverse.ravel()].tolist())
    if not parts:
        return [""] * len(keys)
    return list(map(",".join, zip(*parts)))


def build(program: PrismProgram, given: dict[str, Expr], where: str) -> Built:
    """Explore ``program`` with the constants ``given`` (expressions by name)."""
    layout, init_key, code, tables, actions, commands, labels = _compile(program, given, where)
    out = _explore(
        init_key, (layout.low, layout.high, layout.offset, layout.mask, *code, *tables), program
    )
    if isinstance(out[0], int):
        _raise(out[0], out[1], layout, program, commands, where)
    keys, choice_ptr, choice_action, trans_ptr, trans_next, trans_prob, deadlock = out
    names = tuple(lab.name for lab in program.labels)
    values = tuple(
        (n, _eval_states(keys, layout.low, layout.offset, layout.mask, *code, s, e))  # type: ignore[call-arg]
        for n, (s, e) in zip(names, labels)
    )
    return Built(
        keys,
        layout,
        choice_ptr,
        choice_action,
        tuple(actions),
        trans_ptr,
        trans_next,
        trans_prob,
        deadlock,
        values,
    )


def _explore(init_key: int, tables: tuple, program: PrismProgram):
    """Run :func:`_explore_chunk` to the end, doubling whichever buffer it fills (and
    rehashing when the table is half full); the arrays trimmed to their sizes, or
    ``(status, info)`` for an error."""
    n = 1 << 10
    cap = n
    keys = np.empty(n, dtype=np.int64)
    keys[0] = init_key
    table = _rehash(keys, 1, cap)
    # choice_ptr, deadlock; action, ptr; successor, probability
    rows: list[np.ndarray] = [np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.bool_)]
    choices: list[np.ndarray] = [np.empty(n, dtype=np.int32), np.zeros(n + 2, dtype=np.int64)]
    trans: list[np.ndarray] = [np.empty(n, dtype=np.int32), np.empty(n, dtype=np.float64)]
    info = np.zeros(4, dtype=np.float64)
    st = np.array([0, 1, 0, 0, 0], dtype=np.int64)
    dtmc = program.model_type == "dtmc"
    while True:
        args = (keys, table, rows[0], choices[0], choices[1], *trans, rows[1], info)
        status = _explore_chunk(st, *args, *tables, dtmc)  # type: ignore[call-arg]
        if status != NEED_ROOM:
            break
        which = st[4]
        if which == ROOM_STATES:
            if st[1] + 1 > len(keys):
                keys = _grown(keys, st[1])
            if 2 * (st[1] + 1) > cap:
                cap *= 2
                table = _rehash(keys, st[1], cap)
        elif which == ROOM_ROWS:
            rows = [_grown(a, st[0] + 1) for a in rows]
        elif which == ROOM_CHOICES:
            choices = [_grown(a, st[2] + 1) for a in choices]
        else:
            trans = [_grown(a, st[3]) for a in trans]
    if status:
        return status, info
    S, C, T = int(st[1]), int(st[2]), int(st[3])
    del args, table
    out: tuple[np.ndarray, ...] = (keys, rows[0], choices[0], choices[1], *trans, rows[1])
    for a, n in zip(out, (S, S + 1, C, C + 1, T, T, S)):
        a.resize(n, refcheck=False)  # in place (realloc), no second copy at the peak
    return out


def _grown(a: np.ndarray, used: int) -> np.ndarray:
    """``a`` at twice its size, its first ``used + 1`` entries kept (zeros after)."""
    b = np.zeros(2 * len(a), dtype=a.dtype)
    k = min(used + 1, len(a))
    b[:k] = a[:k]
    return b


def _raise(status, info, layout, program, commands, where) -> None:
    if status == 4:
        raise PrismUnsupported("a dtmc state with commands of different labels")
    _, _, cmd = commands[int(info[0])]
    act = f"[{cmd.action or ''}]"
    if status == 1:
        v = int(info[1])
        value = info[3]
        shown = int(value) if value == math.floor(value) else value
        raise ModelError(
            f"{where}: line {cmd.line}: command {act} sets {layout.names[v]} to {shown}, "
            f"outside its range [{layout.low[v]}..{layout.high[v]}]"
        )
    if status == 2:
        raise ModelError(
            f"{where}: line {cmd.line}: the probabilities of command {act} sum to "
            f"{info[2]:.12g}, not 1"
        )
    raise ModelError(
        f"{where}: line {cmd.line}: command {act} has a negative probability {info[2]:g}"
    )
