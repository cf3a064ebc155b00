"""The one error type of the bags package."""

from __future__ import annotations

__all__ = ["BagError"]


class BagError(ValueError):
    """A bag that cannot give what was asked for; the message is one line naming the path and the cause."""
