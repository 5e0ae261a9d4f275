"""A Storm sparse model as numpy arrays, through Storm's own binary export (UMB).

stormpy gives no buffer view of a model's matrix, and copying it entry by entry through
Python costs more than Storm's whole build. Storm writes the model in its unified Markov
binary format (UMB: an uncompressed tar of little-endian arrays and one JSON index) in
well under a second even for millions of transitions; numpy reads those arrays directly.
The archive goes to a temporary directory in memory (``/dev/shm`` when there is one) and
is deleted at once.
"""

from __future__ import annotations

import json
import os
import tarfile
import tempfile
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass
class StormArrays:
    """What ltlrl reads of a Storm sparse model.

    ``choice_ptr`` (S+1), ``trans_ptr`` (C+1), ``trans_next``/``trans_prob`` (T) as in
    :class:`~ltlrl.models.plmdp.PLMDP`; ``initial`` the initial states; ``choice_label``
    the index into ``choice_labels`` of each choice's label text (Storm joins several
    labels of one choice with ``,``; ``""`` is unlabelled), or None without a choice
    labelling; ``state_labels`` each state label's states as a bool array;
    ``valuations`` each state's packed variable values (S x bytes) and ``variables``
    their layout (name, bit offset, bits, kind, value offset), or None.
    """

    choice_ptr: np.ndarray
    trans_ptr: np.ndarray
    trans_next: np.ndarray
    trans_prob: np.ndarray
    initial: np.ndarray
    choice_labels: list[str]
    choice_label: np.ndarray | None
    state_labels: dict[str, np.ndarray]
    valuations: np.ndarray | None
    variables: list[tuple[str, int, int, str, int]]


def scratch(model: Any) -> tempfile.TemporaryDirectory[str]:
    """A temporary directory for ``model``'s archive: in memory (``/dev/shm``) when it has
    room for it, else the system's temporary directory."""
    need = 24 * model.nr_transitions + 16 * model.nr_choices + 16 * model.nr_states + (1 << 20)
    shm = "/dev/shm"
    where = None
    try:
        st = os.statvfs(shm)
        if os.access(shm, os.W_OK) and st.f_bavail * st.f_frsize > 2 * need:
            where = shm
    except OSError:
        pass
    return tempfile.TemporaryDirectory(prefix="ltlrl-", dir=where)


def export_umb(model: Any, directory: str) -> str:
    """Write ``model`` (a stormpy sparse DTMC or MDP over doubles) as an uncompressed UMB
    archive in ``directory``; its path. The caller may free Storm's model before reading
    it back (:func:`read_umb`), so the two copies are never in memory together."""
    import stormpy.io

    if not hasattr(stormpy.io, "export_to_umb"):
        from ltlrl.models.errors import ModelError

        raise ModelError("reading Storm's models needs stormpy >= 2.0 (its UMB export)")
    options = stormpy.io.UmbExportOptions()
    options.compression = stormpy.io.CompressionMode.NO_COMPRESSION
    path = os.path.join(directory, "model.umb")
    stormpy.io.export_to_umb(model, path, options=options)
    return path


def read_umb(path: str) -> StormArrays:
    """The arrays of a UMB archive written by :func:`export_umb`."""
    with tarfile.open(path) as tar:
        return _read(tar, path)


def storm_arrays(model: Any) -> StormArrays:
    """Copy ``model`` (a stormpy sparse DTMC or MDP over doubles) into numpy arrays."""
    with scratch(model) as tmp:
        return read_umb(export_umb(model, tmp))


def _read(tar: tarfile.TarFile, path: str) -> StormArrays:
    members = {m.name: m for m in tar.getmembers() if m.isfile()}

    def array(name: str, dtype: Any) -> np.ndarray:
        m = members[name]
        count = m.size // np.dtype(dtype).itemsize
        return np.fromfile(path, dtype=dtype, count=count, offset=m.offset_data)

    def narrowed(name: str, chunk: int = 1 << 20) -> np.ndarray:
        """uint64 state numbers as int32, read a chunk at a time (no 8-byte copy)."""
        m = members[name]
        n = m.size // 8
        out = np.empty(n, dtype=np.int32)
        for lo in range(0, n, chunk):
            part = np.fromfile(
                path, dtype="<u8", count=min(chunk, n - lo), offset=m.offset_data + 8 * lo
            )
            out[lo : lo + len(part)] = part
        return out

    def bits(name: str, n: int) -> np.ndarray:
        raw = array(name, np.uint8)
        return np.unpackbits(raw, count=n, bitorder="little").astype(bool)

    def text(name: str) -> str:
        f = tar.extractfile(members[name])
        assert f is not None
        return f.read().decode("utf-8")

    index = json.loads(text("index.json"))
    ts = index["transition-system"]
    S = int(ts["#states"])
    prob_type = ts.get("branch-probability-type", {})
    if prob_type.get("type") != "double" or prob_type.get("size") != 64:
        raise ValueError(f"unsupported probability type {prob_type}")

    if "state-to-choices.bin" in members:
        choice_ptr = array("state-to-choices.bin", "<i8")  # offsets < 2**63: same bits
    else:  # a DTMC: one choice per state
        choice_ptr = np.arange(S + 1, dtype=np.int64)
    trans_ptr = array("choice-to-branches.bin", "<i8")
    trans_next = narrowed("branch-to-target.bin")
    trans_prob = array("branch-to-probability.bin", "<f8")
    is_initial = bits("state-is-initial.bin", S)
    initial = np.flatnonzero(is_initial)

    choice_labels: list[str] = []
    choice_label = None
    if "actions/choices/values.bin" in members:
        offsets = array("actions/choices/string-mapping.bin", "<u8")
        blob = tar.extractfile(members["actions/choices/strings.bin"])
        data = blob.read() if blob is not None else b""
        choice_labels = [
            data[int(a) : int(b)].decode("utf-8") for a, b in zip(offsets[:-1], offsets[1:])
        ]
        choice_label = array("actions/choices/values.bin", "<u4").astype(np.int32)

    state_labels = {"init": is_initial}  # UMB keeps Storm's "init" label apart
    for key, ap in index.get("annotations", {}).get("aps", {}).items():
        name = f"annotations/aps/{key}/states/values.bin"
        if name in members:
            state_labels[ap.get("alias", key)] = bits(name, S)

    valuations, variables = None, []
    classes = index.get("valuations", {}).get("states", {}).get("classes", [])
    if len(classes) == 1 and "valuations/states/valuations.bin" in members:
        bit = 0
        for var in classes[0]["variables"]:
            if "padding" in var:
                bit += int(var["padding"])
                continue
            size = int(var["type"]["size"])
            kind = str(var["type"]["type"])
            variables.append((str(var["name"]), bit, size, kind, int(var.get("offset", 0))))
            bit += size
        width = (bit + 7) // 8
        valuations = array("valuations/states/valuations.bin", np.uint8).reshape(S, width)

    return StormArrays(
        choice_ptr=choice_ptr,
        trans_ptr=trans_ptr,
        trans_next=trans_next,
        trans_prob=trans_prob,
        initial=initial,
        choice_labels=choice_labels,
        choice_label=choice_label,
        state_labels=state_labels,
        valuations=valuations,
        variables=variables,
    )


def valuation_columns(arrays: StormArrays) -> dict[str, list[str]]:
    """Each variable's ``name=value`` text per state (``true``/``false`` for booleans)."""
    raw = arrays.valuations
    if raw is None:
        return {}
    S = raw.shape[0]
    out = {}
    for name, bit, size, kind, offset in arrays.variables:
        lo, hi = bit // 8, (bit + size + 7) // 8
        chunk = np.unpackbits(raw[:, lo:hi], axis=1, bitorder="little")
        chunk = chunk[:, bit - 8 * lo : bit - 8 * lo + size].astype(np.int64)
        values = chunk @ (np.int64(1) << np.arange(size, dtype=np.int64)) if size else np.zeros(S)
        if kind == "bool":
            table = np.array([f"{name}=false", f"{name}=true"], dtype=object)
            out[name] = table[values.astype(np.int64)].tolist()
            continue
        if kind == "int":  # two's complement
            values = np.where(values >= 1 << (size - 1), values - (1 << size), values)
        elif kind != "uint":
            raise ValueError(f"unsupported valuation type {kind!r} of {name!r}")
        values = values + offset
        uniq, inverse = np.unique(values, return_inverse=True)
        table = np.array([f"{name}={int(u)}" for u in uniq], dtype=object)
        out[name] = table[inverse.ravel()].tolist()
    return out
