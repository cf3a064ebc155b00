"""Flat parameters of a model for the compiled kernels (the Python side of ``core/compiled``).

Every library effect exports ``compiled_params() -> (code, params (k,))``; ``pack(model)``
concatenates them into ``P`` (float64) and a table ``E`` (n_effects, 4) of ``(code, offset in P,
length, first state index or -1)``, in model order (input effects first). An effect whose
``compiled_params`` returns None (a user's new effect) makes ``pack`` return None: the model then
runs on the Python path (``model.evaluate``), with the same results.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .buffers import BodyArrays, body_arrays


class Packed:
    """Flat arrays of a model for the kernels (see the module docstring).

    Attributes:
        E: (n_effects, 4) int64 table. P: (p,) float64 parameters.
        body: the ``BodyArrays`` of the model's ``Body``.
    """

    def __init__(self, model: Any, E: np.ndarray, P: np.ndarray) -> None:
        self.E = E
        self.P = P
        self.body: BodyArrays = body_arrays(model.body)
        self.nq = model.nq
        self.nb = model.n_bellows
        self.nx = model.nx


def pack(model: Any) -> Packed | None:
    """Flat parameters of every effect of ``model`` (active and internal), or None (Python path)."""
    rows = []
    parts = []
    off = 0
    sl = model.state_slices
    for n, e in model.all_effects():
        if e.kind == "measurement":
            continue
        cp = e.compiled_params()
        if cp is None:
            return None
        code, arr = cp
        arr = np.ascontiguousarray(arr, dtype=float).ravel()
        s = sl.get(n)
        rows.append((int(code), off, arr.size, -1 if s is None else s.start))
        parts.append(arr)
        off += arr.size
    E = np.array(rows, dtype=np.int64).reshape(-1, 4)
    P = np.concatenate(parts) if parts else np.zeros(0)
    return Packed(model, E, P)


def pack_partial(model: Any) -> tuple[Packed | None, list[str]]:
    """The dynamics effects of ``model`` that have ``compiled_params`` packed (for their K, D by
    ``evaluate.stiffness_damping`` on the Python path), and the names of the others (None if none packs)."""
    rows = []
    parts = []
    others = []
    off = 0
    for n, e in model.all_effects():
        if e.kind != "dynamics":
            continue
        cp = e.compiled_params()
        if cp is None:
            others.append(n)
            continue
        code, arr = cp
        arr = np.ascontiguousarray(arr, dtype=float).ravel()
        rows.append((int(code), off, arr.size, -1))
        parts.append(arr)
        off += arr.size
    if not rows:
        return None, others
    return Packed(model, np.array(rows, dtype=np.int64).reshape(-1, 4), np.concatenate(parts)), others
