"""One serialized message of a bag, as every reader of the package hands it out."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["RawMessage"]


@dataclass(frozen=True)
class RawMessage:
    """One serialized message of a bag.

    Attributes:
        topic: topic name. msgtype: ``pkg/msg/Name``.
        log_time_ns: receive (log) time [ns since the epoch].
        data: CDR serialized bytes.
    """

    topic: str
    msgtype: str
    log_time_ns: int
    data: bytes
