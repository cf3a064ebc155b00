"""Crash-tolerant reading of one mcap file with the ``mcap`` library's stream reader.

A recorder killed with SIGKILL (or a disk that filled up, a copy cut short) leaves an mcap file
without summary and footer, often ending inside a chunk. :func:`recover_mcap` reads it record by
record with :class:`mcap.stream_reader.StreamReader` and keeps

- every complete record (schemas, channels, messages, complete chunks, CRC-checked);
- the complete messages of an uncompressed chunk cut in the middle (a compressed one is lost whole);

and says where the readable data end (byte offset and log time). This is the one recovery of the
repository: ``soft_model.bags.reader`` falls back to it for damaged files, ``soft-bag reindex``
rewrites its result as a closed bag. No rclpy.
"""

from __future__ import annotations

import io
import struct
from dataclasses import dataclass, field
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, DataEnd, Footer, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from soft_model.bags.errors import BagError
from soft_model.bags.raw import RawMessage

__all__ = ["MCAP_MAGIC", "RecoveredChannel", "Recovery", "recover_mcap"]

MCAP_MAGIC = b"\x89MCAP0\r\n"
_CHUNK_OPCODE = 0x06
_DAMAGE = (McapError, struct.error, ValueError, EOFError, UnicodeDecodeError, MemoryError)


@dataclass(frozen=True)
class RecoveredChannel:
    """A channel of the file with its schema.

    Attributes:
        topic, msgtype: topic name and ``pkg/msg/Name`` ('' if the schema was lost).
        encoding: message encoding ('cdr'). msgdef: schema text (ros2msg), '' if lost.
        metadata: channel metadata (rosbag2 stores ``offered_qos_profiles`` there).
    """

    topic: str
    msgtype: str
    encoding: str
    msgdef: str
    metadata: dict[str, str]


@dataclass
class Recovery:
    """What a linear read of an mcap file found.

    Attributes:
        path: the file. size_bytes: its size [B].
        channels: channel id -> channel. messages: readable messages in file order.
        closed: the data-end or footer record was reached (the file was closed by its writer).
        good_bytes: offset of the end of the last record read whole (or salvaged) [B].
        partial_chunk_messages: messages salvaged from an uncompressed chunk cut in the middle.
        damage: '' for a closed file, else one line on why reading stopped.
    """

    path: Path
    size_bytes: int
    channels: dict[int, RecoveredChannel] = field(default_factory=dict)
    messages: list[RawMessage] = field(default_factory=list)
    closed: bool = False
    good_bytes: int = 0
    partial_chunk_messages: int = 0
    damage: str = ""

    @property
    def dropped_bytes(self) -> int:
        """Bytes after the last readable record (0 for a closed file) [B]."""
        return 0 if self.closed else max(0, self.size_bytes - self.good_bytes)


class _Scan:
    """State of one scan: schemas and channels seen so far, and the messages."""

    def __init__(self, rec: Recovery) -> None:
        self.rec = rec
        self.schemas: dict[int, Schema] = {}

    def take(self, record: object) -> None:
        """Keep a schema, channel or message record (others are index records: ignored)."""
        if isinstance(record, Schema):
            self.schemas[record.id] = record
        elif isinstance(record, Channel):
            schema = self.schemas.get(record.schema_id)
            self.rec.channels[record.id] = RecoveredChannel(
                topic=record.topic,
                msgtype=schema.name if schema is not None else "",
                encoding=record.message_encoding,
                msgdef=schema.data.decode("utf-8", "replace") if schema is not None else "",
                metadata=dict(record.metadata),
            )
        elif isinstance(record, Message):
            ch = self.rec.channels.get(record.channel_id)
            if ch is not None:
                self.rec.messages.append(RawMessage(ch.topic, ch.msgtype, int(record.log_time), record.data))

    def salvage(self, data: bytes) -> int:
        """Complete records of the uncompressed body of a cut chunk; returns the messages kept."""
        before = len(self.rec.messages)
        try:
            for record in StreamReader(io.BytesIO(data), skip_magic=True).records:
                self.take(record)
        except _DAMAGE:
            pass  # the cut: every record before it is kept
        return len(self.rec.messages) - before


def _salvage_tail(scan: _Scan, tail: bytes) -> None:
    """The records of a chunk cut in the middle (``tail`` starts at its opcode)."""
    if len(tail) < 9 or tail[0] != _CHUNK_OPCODE:
        return
    try:
        from mcap.data_stream import ReadDataStream

        chunk = Chunk.read(ReadDataStream(io.BytesIO(tail[9:])))
    except _DAMAGE:
        return
    if chunk.compression == "":
        scan.rec.partial_chunk_messages = scan.salvage(chunk.data)


def recover_mcap(path: str | Path) -> Recovery:
    """Every readable message of an mcap file, closed or cut anywhere.

    Raises:
        BagError: the file does not start with the mcap magic (not an mcap file).
    """
    path = Path(path)
    with path.open("rb") as fh:
        if fh.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise BagError(f"not a bag: {path} is not an mcap file (bad magic)")
        fh.seek(0)
        rec = Recovery(path=path, size_bytes=path.stat().st_size, good_bytes=len(MCAP_MAGIC))
        scan = _Scan(rec)
        reader = StreamReader(fh, emit_chunks=True, record_size_limit=rec.size_bytes)
        try:
            for record in reader.records:
                if isinstance(record, (DataEnd, Footer)):
                    rec.closed = True
                    break
                if isinstance(record, Chunk):
                    for inner in breakup_chunk(record, validate_crc=True):
                        scan.take(inner)
                else:
                    scan.take(record)
                rec.good_bytes = fh.tell()
        except _DAMAGE as exc:
            fh.seek(rec.good_bytes)
            _salvage_tail(scan, fh.read())
            what = "ends" if isinstance(exc, (McapError, EOFError)) and not str(exc) else "is damaged"
            rec.damage = f"{path.name} {what} after byte {rec.good_bytes} of {rec.size_bytes}"
    if not rec.closed and not rec.damage:
        rec.damage = f"{path.name} has no footer (not closed by its writer)"
    return rec
