"""Former home of the compiled path, now ``core/compiled/``: ``pack`` for callers that ask whether a
model runs compiled (``fast.pack(model) is None`` means the Python path)."""

from __future__ import annotations

from .compiled.pack import Packed, pack, pack_partial

__all__ = ["Packed", "pack", "pack_partial"]
