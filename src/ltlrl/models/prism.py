"""PRISM import: ltlrl's own builder, or Storm's through stormpy.

Two builders make the same model (``builder=``):

- ``"native"``: ltlrl's own parser and explorer (:mod:`ltlrl.models.prism_lang`,
  :mod:`ltlrl.models.prism_explore`; numpy and numba, no stormpy), for the language
  subset that module lists. It follows Storm's semantics and explores in Storm's order,
  so states, choices and rows come out numbered as Storm numbers them;
- ``"storm"``: Storm parses and builds an explicit sparse model (optional dependency:
  ``pip install 'ltlrl[prism]'``), copied into a :class:`PLMDP` in bulk (through Storm's
  binary export, :mod:`ltlrl.models.storm_arrays`; no Python loop per state or row);
- ``"auto"`` (the default): native, and Storm for a model that uses anything outside
  the native subset (and for its syntax errors, so that they read as Storm's).

The model either way:

- states: Storm's reachable states, in Storm's order, named by their valuations
  (``"x=0,y=1"``, booleans as ``true``/``false``; variables in Storm's order for Storm's
  build, in declaration order, globals first, for the native one: the same on models
  that declare their global variables first); the names are made on first use
  (:class:`~ltlrl.models.names.LazyNames`: Storm builds without state valuations, which
  cost about a fifth of its build, and a display that needs a name rebuilds once with
  them); ``initial`` is the model's single initial state;
- actions: the command labels (``[a] ...`` gives ``a``); unlabelled commands, and the
  self-loops Storm adds to deadlock states, are ``tau``. When a state has several choices
  with the same name, the second is ``a#2``, the third ``a#3``, and so on;
- labels: every ``label "x" = ...;`` is the proposition ``x`` (in declaration order);
  Storm's built-in ``init`` and ``deadlock`` are left out unless ``builtin_labels``.
  Each state's label is its set of labels with probability 1 (PRISM labels are
  deterministic), so the word is L(s0) L(s1) ... exactly as in Storm/PRISM.

The state space is the whole reachable one, as PRISM and Modest's mcsta build it, since
an LTL task may look anywhere. Storm, when it is given the property to check, makes the
states that decide it terminal (it explores nothing past the targets of ``F "target"``):
that is why it counts 307,523 states for QVBS's pnueli-zuck.5 where ltlrl and mcsta count
397,435 (Storm built without a property counts 397,435 too); the values agree.

Constants: ``constants`` gives values as a mapping (``{"N": 3, "p": 0.5}``) or a PRISM-style
string (``"N=3,p=0.5"``). Undefined constants must all be given. A constant that has a
default in the file (``const int N = 5;``) may be overridden too: Storm refuses to redefine
a constant, so the default is removed from a copy of the source text before parsing.
"""

from __future__ import annotations

import math
import numbers
import os
import re
import tempfile
from collections.abc import Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from ltlrl.models.errors import MissingConstantsError, ModelError
from ltlrl.models.names import LazyNames
from ltlrl.models.plmdp import PLMDP
from ltlrl.models.prism_explore import build
from ltlrl.models.prism_lang import PrismUnsupported, parse_expression, parse_program
from ltlrl.models.storm_arrays import (
    StormArrays,
    export_umb,
    read_umb,
    scratch,
    storm_arrays,
    valuation_columns,
)

__all__ = ["BUILDERS", "load_prism"]

#: ``load_prism``'s builders; the first is the default.
BUILDERS = ("auto", "native", "storm")

UNLABELLED_ACTION = "tau"
BUILTIN_LABELS = ("init", "deadlock")
_MAX_PROPS = 63  # label sets are int64 bitmasks
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def load_prism(
    path: str | os.PathLike[str],
    constants: Mapping[str, object] | str | None = None,
    *,
    builtin_labels: bool = False,
    builder: str = BUILDERS[0],
) -> PLMDP:
    """Load a PRISM ``mdp``/``dtmc`` file as a PL-MDP with deterministic labels.

    Raises :class:`ModelError` (one line, naming the file) for a missing file, a syntax
    error, undefined or unknown constants, several initial states, an update out of a
    variable's range, probabilities not summing to one, or an unsupported model type.
    """
    if builder not in BUILDERS:
        raise ModelError(f"unknown PRISM builder {builder!r} (one of: {', '.join(BUILDERS)})")
    p = Path(path)
    where = str(path)
    unsupported = None
    if builder != "storm":
        if not p.is_file():
            raise ModelError(f"no such model file: {where}")
        definitions = _normalise_constants(constants, where)
        try:
            return _load_native(p, where, definitions, builtin_labels)
        except PrismUnsupported as e:
            if builder == "native":
                raise ModelError(
                    f"{where}: not in the PRISM subset ltlrl builds itself ({e}); "
                    "use builder='storm'"
                ) from None
            unsupported = str(e)
    try:
        import stormpy
    except ImportError:
        if unsupported is not None:
            raise ModelError(
                f"{where}: {unsupported}: outside ltlrl's own PRISM builder; Storm's "
                "needs stormpy: pip install 'ltlrl[prism]'"
            ) from None
        raise ModelError("PRISM models need stormpy: pip install 'ltlrl[prism]'") from None

    if not p.is_file():
        raise ModelError(f"no such model file: {where}")
    definitions = _normalise_constants(constants, where)
    with _quiet(stormpy):
        program = _parse(stormpy, p, where, definitions)
        arrays, transitions = _built_arrays(stormpy, program, where)
        return _to_plmdp(stormpy, arrays, transitions, program, p, where, builtin_labels)


# --------------------------------------------------------------------------------------
# The native builder
# --------------------------------------------------------------------------------------


def _load_native(p: Path, where: str, definitions: dict[str, str], builtin_labels: bool) -> PLMDP:
    try:
        source = p.read_text(encoding="utf-8", errors="replace")
    except OSError as e:
        raise ModelError(f"{where}: cannot read the file ({e.strerror})") from None
    program = parse_program(source)
    _check_known(definitions, [c.name for c in program.constants], where)
    given = {name: parse_expression(text) for name, text in definitions.items()}
    built = build(program, given, where)
    S = len(built.keys)
    action_names, choice_action = _name_actions(
        ["", *built.actions], built.choice_action, built.choice_ptr, where
    )
    present = dict(built.labels)
    props = [name for name, _ in built.labels]
    if builtin_labels:
        initial = np.zeros(S, dtype=bool)
        initial[0] = True
        present = {**present, "init": initial, "deadlock": built.deadlock}
        props += [b for b in BUILTIN_LABELS if b not in props]
    return _deterministic_plmdp(
        where,
        state_names=LazyNames(S, built.namer()),
        action_names=action_names,
        initial=0,
        choice_ptr=built.choice_ptr,
        choice_action=choice_action,
        trans_ptr=built.trans_ptr,
        trans_next=built.trans_next,
        trans_prob=built.trans_prob,
        props=tuple(props),
        label_set=_label_masks(props, present, S, where),
        name=p.stem,
    )


def _check_known(definitions: Mapping[str, str], declared: list[str], where: str) -> None:
    unknown = [n for n in definitions if n not in declared]
    if unknown:
        listing = ", ".join(declared) or "none"
        raise ModelError(
            f"{where}: unknown constant{'s' * (len(unknown) > 1)} "
            f"{', '.join(unknown)} (the model declares: {listing})"
        )


# --------------------------------------------------------------------------------------
# Parsing and constants
# --------------------------------------------------------------------------------------


@contextmanager
def _quiet(stormpy):
    """Silence Storm's own log output; errors reach the caller as ModelError instead."""
    dev = stormpy.developer
    old = dev.get_log_level()
    dev.set_log_level(dev.LogLevel.OFF)
    try:
        yield
    finally:
        dev.set_log_level(old)


def _normalise_constants(constants, where: str) -> dict[str, str]:
    """Constant definitions as ``name -> PRISM expression text``, in the order given."""
    if constants is None:
        return {}
    out: dict[str, str] = {}
    if isinstance(constants, str):
        for part in _split_top_level(constants):
            if not part.strip():
                continue
            name, eq, value = part.partition("=")
            name, value = name.strip(), value.strip()
            if not eq or not _NAME.match(name) or not value:
                raise ModelError(
                    f"{where}: bad constant definition {part.strip()!r} "
                    "(expected NAME=VALUE, e.g. 'N=3,p=0.5')"
                )
            out[name] = value
        return out
    if not isinstance(constants, Mapping):
        raise ModelError(f"{where}: constants must be a mapping or a string like 'N=3,p=0.5'")
    for name, value in constants.items():
        if not isinstance(name, str) or not _NAME.match(name):
            raise ModelError(f"{where}: bad constant name {name!r}")
        if isinstance(value, bool | np.bool_):
            text = "true" if value else "false"
        elif isinstance(value, numbers.Integral):
            text = str(int(value))
        elif isinstance(value, numbers.Real):
            text = _float_text(float(value), name, where)
        elif isinstance(value, str) and value.strip():
            text = value.strip()
        else:
            raise ModelError(
                f"{where}: constant {name!r} has unsupported value {value!r} "
                "(use a bool, int, float or PRISM expression text)"
            )
        out[name] = text
    return out


def _float_text(x: float, name: str, where: str) -> str:
    """A float as PRISM text: its short decimal form, or an exact fraction when that
    form needs an exponent (Storm's expression parser has no ``1e-9``)."""
    if not math.isfinite(x):
        raise ModelError(f"{where}: constant {name!r} must be finite, not {x!r}")
    text = repr(x)
    if "e" in text or "E" in text:
        num, den = x.as_integer_ratio()
        text = f"{num}/{den}" if num >= 0 else f"-({-num}/{den})"
    return text


def _split_top_level(text: str) -> list[str]:
    """Split at commas that are not inside parentheses (``N=min(2,3),p=0.5``)."""
    parts, depth, start = [], 0, 0
    for i, ch in enumerate(text):
        if ch == "(":
            depth += 1
        elif ch == ")":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    parts.append(text[start:])
    return parts


def _storm_message(exc: BaseException, where: str, source_path: str | None = None) -> str:
    """One line from a Storm exception: drop the C++ exception class, keep the first line,
    and add the source line a parse error points at."""
    text = str(exc).strip()
    if source_path:
        text = text.replace(source_path, where)
    text = re.sub(r"^(?:[A-Za-z]+(?:Exception|Error):\s*)+", "", text)
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if not lines:
        return f"{where}: {type(exc).__name__}"
    msg = re.sub(r"[,:]?\s*here:?$", "", lines[0].strip()).rstrip(":,")
    msg = re.sub(r"\s+", " ", msg)
    if len(lines) > 1 and not set(lines[1].strip()) <= {"^"}:
        msg += f" near: {lines[1].strip()}"
    return f"{where}: {msg}"


def _formula_line(source: str, message: str) -> str:
    """Storm reports a bad ``formula p = ...`` without its line; find it."""
    m = re.search(r"formula '([A-Za-z_][A-Za-z0-9_]*)'", message)
    if not m:
        return message
    pat = re.compile(rf"^\s*formula\s+{re.escape(m.group(1))}\s*=\s*(.*?);?\s*$")
    for i, line in enumerate(source.splitlines(), 1):
        found = pat.match(line)
        if found:
            return f"{message} (line {i}: {found.group(1).strip()})"
    return message


def _parse_file(stormpy, file: str, where: str, source: str):
    try:
        return stormpy.parse_prism_program(file, prism_compatibility=True)
    except Exception as e:  # Storm raises RuntimeError/StormError with C++ text
        message = _formula_line(source, _storm_message(e, where, file))
        if "<=>" in message:
            message += " (Storm does not read PRISM's '<=>'; for booleans write (a) = (b))"
        raise ModelError(message) from None


def _parse(stormpy, p: Path, where: str, definitions: dict[str, str]):
    try:
        source = p.read_text(encoding="utf-8", errors="replace")
    except OSError as e:
        raise ModelError(f"{where}: cannot read the file ({e.strerror})") from None
    program = _parse_file(stormpy, str(p), where, source)
    if definitions:
        declared = {c.name: c for c in program.constants}
        _check_known(definitions, list(declared), where)
        overridden = [n for n in definitions if declared[n].defined]
        if overridden:
            program = _parse_without_defaults(stormpy, source, overridden, where)
        spec = ",".join(f"{n}={v}" for n, v in definitions.items())
        try:
            program, _ = stormpy.instantiate_constants(program, spec)
        except Exception as e:
            detail = _storm_message(e, where)[len(where) + 2 :]
            raise ModelError(f"{where}: constants: {detail}") from None
    if program.has_undefined_constants:
        raise MissingConstantsError(where, [c.name for c in program.get_undefined_constants()])
    model_type = str(program.model_type).rsplit(".", 1)[-1]
    if model_type not in ("MDP", "DTMC"):
        raise ModelError(
            f"{where}: {model_type.lower()} models are not supported (only mdp and dtmc)"
        )
    return program


def _parse_without_defaults(stormpy, source: str, names: list[str], where: str):
    """Re-parse ``source`` with the defaults of the constants ``names`` removed."""
    comments = [m.span() for m in re.finditer(r"//[^\n]*", source)]

    def in_comment(pos: int) -> bool:
        return any(a <= pos < b for a, b in comments)

    text = source
    for name in names:
        pat = re.compile(rf"(\bconst\s+(?:(?:int|double|bool)\s+)?{re.escape(name)})\s*=([^;]*);")
        hits = [m for m in pat.finditer(text) if not in_comment(m.start())]
        if len(hits) != 1:
            raise ModelError(
                f"{where}: cannot override constant {name!r}: its declaration "
                "'const ... = ...;' was not found"
            )
        m = hits[0]
        # Keep the line structure so that Storm's line numbers stay right.
        replacement = m.group(1) + ";" + "\n" * m.group(0).count("\n")
        text = text[: m.start()] + replacement + text[m.end() :]
        comments = [m.span() for m in re.finditer(r"//[^\n]*", text)]
    fd, tmp = tempfile.mkstemp(suffix=".prism", prefix="ltlrl-")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        return _parse_file(stormpy, tmp, where, text)
    finally:
        os.unlink(tmp)


def _build(stormpy, program, where: str, *, valuations: bool = False):
    """Storm's explicit model: all labels, choice labels (the action names), and state
    valuations only when asked (they cost about a fifth of the build)."""
    options = stormpy.BuilderOptions()
    options.set_build_all_labels()
    options.set_build_choice_labels()
    if valuations:
        options.set_build_state_valuations()
    try:
        return stormpy.build_model(program, options=options)
    except Exception as e:
        message = _storm_message(e, where)
        if "initial state" in message:
            message += _fractional_inits(program)
        raise ModelError(message) from None


def _fractional_inits(program) -> str:
    """Explain the usual cause of "no single initial state": an integer variable whose
    initial value is a fraction (in PRISM ``M/2`` is a real, 3.5 for M = 7)."""
    found = []
    variables = list(program.global_integer_variables)
    for module in program.modules:
        variables += list(module.integer_variables)
    for var in variables:
        try:
            value = var.initial_value_expression.evaluate_as_double()
        except Exception:
            continue
        if value != int(value):
            found.append(f"{var.name} starts at {var.initial_value_expression} = {value:g}")
    if not found:
        return ""
    return (
        f" ({'; '.join(found)}, not an integer: in PRISM '/' is real division; "
        "use floor(...) or override the constant)"
    )


# --------------------------------------------------------------------------------------
# Copying Storm's sparse model into PLMDP arrays
# --------------------------------------------------------------------------------------


def _built_arrays(stormpy, program, where: str) -> tuple[StormArrays, int]:
    """Storm's model as arrays, and Storm's transition count. Storm's model is written
    out and freed before its arrays are read back, so that the two copies are never in
    memory together."""
    path, transitions, tmp = _build_and_export(stormpy, program, where)
    with tmp:
        return read_umb(path), transitions


def _build_and_export(stormpy, program, where: str):
    model = _build(stormpy, program, where)
    initial = list(model.initial_states)
    if len(initial) != 1:
        raise ModelError(
            f"{where}: the model has {len(initial)} initial states; exactly one is needed"
        )
    tmp = scratch(model)
    try:
        return export_umb(model, tmp.name), model.nr_transitions, tmp
    except BaseException:
        tmp.cleanup()
        raise


def _to_plmdp(
    stormpy,
    arrays: StormArrays,
    storm_transitions: int,
    program,
    p: Path,
    where: str,
    builtin_labels: bool,
) -> PLMDP:
    S = len(arrays.choice_ptr) - 1
    initial = arrays.initial
    C = len(arrays.trans_ptr) - 1
    if len(initial) != 1 or arrays.choice_ptr[-1] != C:
        raise ModelError(f"{where}: unexpected choice structure in Storm's model")

    trans_ptr, trans_next, trans_prob = arrays.trans_ptr, arrays.trans_next, arrays.trans_prob
    keep = trans_prob > 0
    if not keep.all():  # Storm keeps explicit zeros of some updates; a PL-MDP does not
        row_of = np.repeat(np.arange(C, dtype=np.int64), np.diff(trans_ptr))
        trans_ptr = np.zeros(C + 1, dtype=np.int64)
        np.cumsum(np.bincount(row_of[keep], minlength=C), out=trans_ptr[1:])
        trans_next, trans_prob = trans_next[keep], trans_prob[keep]

    texts = arrays.choice_labels
    if arrays.choice_label is None or not texts:
        texts, base = [""], np.zeros(C, dtype=np.int32)
    else:
        base = arrays.choice_label
    action_names, choice_action = _name_actions(texts, base, arrays.choice_ptr, where)
    props, masks = _labels(arrays, program, S, where, builtin_labels)

    return _deterministic_plmdp(
        where,
        state_names=_state_names(stormpy, program, where, S, storm_transitions),
        action_names=action_names,
        initial=int(initial[0]),
        choice_ptr=arrays.choice_ptr,
        choice_action=choice_action,
        trans_ptr=trans_ptr,
        trans_next=trans_next,
        trans_prob=trans_prob,
        props=props,
        label_set=masks,
        name=p.stem,
    )


def _deterministic_plmdp(where: str, **arrays: Any) -> PLMDP:
    """The PL-MDP of a PRISM model (one label per state, with probability 1: PRISM's
    labels are deterministic), validated; its errors name the file."""
    S = len(arrays["label_set"])
    plmdp = PLMDP(
        label_ptr=np.arange(S + 1, dtype=np.int64),
        label_prob=np.ones(S, dtype=np.float64),
        **arrays,
    )
    try:
        plmdp.validate()
    except ModelError as e:
        raise ModelError(f"{where}: {e}") from None
    return plmdp


def _name_actions(
    texts: list[str], base: np.ndarray, choice_ptr: np.ndarray, where: str
) -> tuple[tuple[str, ...], np.ndarray]:
    """Name each choice by its command label (``texts[base[c]]``, "" for none);
    disambiguate repeats within a state."""
    C = len(base)
    # Storm joins the labels of merged commands (a DTMC) with ","; ltlrl's name is "a+b".
    base_names = ["+".join(sorted(t.split(","))) if t else UNLABELLED_ACTION for t in texts]
    S = len(choice_ptr) - 1

    # Occurrence number of each choice's name within its state, one name at a time (a few
    # passes over int32 arrays rather than a sort of all choices).
    state_of = np.repeat(np.arange(S, dtype=np.int32), np.diff(choice_ptr))
    rank = np.zeros(C, dtype=np.int32)
    for b in range(len(base_names)):
        hit = base == b
        if hit.any():
            seen = np.cumsum(hit, dtype=np.int32)
            before = np.r_[np.int32(0), seen][choice_ptr[:-1]]
            rank[hit] = seen[hit] - 1 - before[state_of[hit]]
    del state_of

    # Actions (name, occurrence) in order of first appearance.
    found = []
    for b in range(len(base_names)):
        hit = base == b
        for r in range(int(rank[hit].max(initial=-1)) + 1):
            first = int(np.argmax(hit & (rank == r)))
            found.append((first, b, r))
    found.sort()
    table = np.zeros((len(base_names), int(rank.max(initial=0)) + 1), dtype=np.int32)
    names = []
    for i, (_, b, r) in enumerate(found):
        table[b, r] = i
        names.append(base_names[b] if r == 0 else f"{base_names[b]}#{r + 1}")
    if len(set(names)) != len(names):  # a real action is called like a suffixed one
        raise ModelError(
            f"{where}: action names collide after disambiguation: "
            + ", ".join(sorted(n for n in set(names) if names.count(n) > 1))
        )
    return tuple(names), table[base, rank]


def _labels(arrays: StormArrays, program, S: int, where: str, builtin_labels: bool):
    present = arrays.state_labels
    props = [lab.name for lab in program.labels]
    if builtin_labels:
        props += [b for b in BUILTIN_LABELS if b in present and b not in props]
    return tuple(props), _label_masks(props, present, S, where)


def _label_masks(props: list[str], present: Mapping[str, np.ndarray], S: int, where: str):
    """Each state's labels as a bitmask over ``props`` (``present``: a bool per state)."""
    if len(props) > _MAX_PROPS:
        raise ModelError(f"{where}: {len(props)} labels; at most {_MAX_PROPS} are supported")
    masks = np.zeros(S, dtype=np.int64)
    for i, name in enumerate(props):
        if name not in present:
            raise ModelError(f"{where}: label {name!r} was not built")
        masks |= present[name].astype(np.int64) << np.int64(i)
    return masks


def _state_names(stormpy, program, where: str, S: int, transitions: int) -> LazyNames:
    """The states' names by their valuations, made when first asked for.

    Storm's build is cheaper without state valuations, and ``check`` never shows a
    state's name; a display that does rebuilds the model with valuations once (Storm's
    exploration order does not depend on that option; the counts are checked).
    """

    def make() -> list[str]:
        with _quiet(stormpy):
            model = _build(stormpy, program, where, valuations=True)
            if model.nr_states != S or model.nr_transitions != transitions:
                raise ModelError(f"{where}: Storm built a different model the second time")
            if not model.has_state_valuations():
                return [f"s{i}" for i in range(S)]
            order = [v.name for v in model.state_valuations.get_all_variables()]
            columns = valuation_columns(storm_arrays(model))
        del model
        if not columns or set(order) != set(columns):
            return [f"s{i}" for i in range(S)]
        names = list(map(",".join, zip(*(columns[v] for v in order))))
        return names if len(set(names)) == S else [f"s{i}" for i in range(S)]

    return LazyNames(S, make)


def _prefixless(values: list[str]) -> list[str]:
    return values
