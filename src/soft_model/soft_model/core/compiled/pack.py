"""Flat parameters of a model for the compiled kernels (the Python side of ``core/compiled``).

Every library effect exports ``compiled_params() -> (kernels, params (k,))``; ``pack(model)``
concatenates the params into ``P`` (float64) and a table ``E`` (n_effects, 4) of ``(code, offset
in P, length, first state index or -1)``, in model order (input effects first); the code of a
kernel set is its number in the generated ``dispatch.CODES``. An effect whose ``compiled_params``
returns None (a user's new effect), or whose kernels the generated dispatcher does not know (an
effect registered after ``dispatch.py`` was generated), makes ``pack`` return None: the model then
runs on the Python path (``model.evaluate``), with the same results; ``why_not_compiled`` says why.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..effects.base import kernel_key
from .buffers import BodyArrays, body_arrays
from .dispatch import CODES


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


def _code(e: Any) -> tuple[int, np.ndarray] | str:
    """(code, flat params) of an effect on the compiled path, or why it has none."""
    cp = e.compiled_params()
    if cp is None:
        return f"{e.name} has no compiled_params"
    kernels, arr = cp
    code = CODES.get(kernel_key(kernels))
    if code is None:
        return (f"{e.name} has compiled kernels that core/compiled/dispatch.py does not know: run "
                "`python -m soft_model.tools.generate_dispatch` to compile them in")  # fmt: skip
    if e.n_states() and not (kernels.rate is not None and (kernels.joint_state or kernels.input_decay)):
        return f"{e.name} has states without a rate and joint_state or input_decay kernel"
    return code, np.ascontiguousarray(arr, dtype=float).ravel()


def why_not_compiled(model: Any) -> str:
    """Why ``pack(model)`` is None ('' when it is not)."""
    for _n, e in model.all_effects():
        if e.kind != "measurement":
            c = _code(e)
            if isinstance(c, str):
                return c
    return ""


def pack(model: Any) -> Packed | None:
    """Flat parameters of every effect of ``model`` (active and internal), or None (Python path)."""
    rows = []
    parts = []
    off = 0
    sl = model.state_slices
    for n, e in model.all_effects():
        if e.kind == "measurement":
            continue
        c = _code(e)
        if isinstance(c, str):
            return None
        code, arr = c
        s = sl.get(n)
        rows.append((code, off, arr.size, -1 if s is None else s.start))
        parts.append(arr)
        off += arr.size
    E = np.array(rows, dtype=np.int64).reshape(-1, 4)
    P = np.concatenate(parts) if parts else np.zeros(0)
    return Packed(model, E, P)


def pack_partial(model: Any) -> tuple[Packed | None, list[str]]:
    """The dynamics effects of ``model`` that run compiled packed (for their K, D by
    ``evaluate.stiffness_damping`` on the Python path), and the names of the others (None if none packs)."""
    rows = []
    parts = []
    others = []
    off = 0
    for n, e in model.all_effects():
        if e.kind != "dynamics":
            continue
        c = _code(e)
        if isinstance(c, str):
            others.append(n)
            continue
        code, arr = c
        rows.append((code, off, arr.size, -1))
        parts.append(arr)
        off += arr.size
    if not rows:
        return None, others
    return Packed(model, np.array(rows, dtype=np.int64).reshape(-1, 4), np.concatenate(parts)), others
