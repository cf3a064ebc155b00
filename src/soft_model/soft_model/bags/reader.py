"""Serialized messages of a bag, intact or damaged, with a one-line account of what is missing.

``read_messages(path)`` opens a rosbag2 directory (``metadata.yaml`` + ``.mcap``/``.db3``), a
directory without ``metadata.yaml`` or a bare storage file. Intact bags go through ``rosbags``'
Reader; an mcap file it refuses (recorder killed, copy cut short) goes through the one recovery of
the package (:func:`soft_model.bags.recovery.recover_mcap`), and the result says where the bag was
cut: ``bag cut at 14.2 s of 30 s: 47 % of its messages read`` (the totals come from
``metadata.yaml`` when the bag has one). No rclpy.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from rosbags.rosbag2 import Reader

from soft_model.bags.errors import BagError
from soft_model.bags.raw import RawMessage
from soft_model.bags.recovery import MCAP_MAGIC, Recovery, recover_mcap

__all__ = ["BagCut", "BagMessages", "BagTotals", "one_line", "read_messages", "read_totals", "warn"]

LOG = logging.getLogger("soft_model.bags")


def one_line(exc: BaseException) -> str:
    """An exception as one short line."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 200 else text[:197] + "..."


def warn(text: str) -> None:
    """A warning about a bag, one line on stderr (``logging``'s last-resort handler, or the app's)."""
    LOG.warning("warning: %s", text)


@dataclass(frozen=True)
class BagTotals:
    """What ``metadata.yaml`` says the bag holds (written when the recording was closed).

    Attributes:
        start_ns: first message [ns since epoch]. duration_s: span [s]. messages: message count.
    """

    start_ns: int
    duration_s: float
    messages: int


def read_totals(directory: Path) -> BagTotals | None:
    """The totals of ``directory/metadata.yaml``, or None without a readable one."""
    meta = directory / "metadata.yaml"
    if not meta.is_file():
        return None
    try:
        info = (yaml.safe_load(meta.read_text()) or {})["rosbag2_bagfile_information"]
        return BagTotals(
            start_ns=int(info["starting_time"]["nanoseconds_since_epoch"]),
            duration_s=int(info["duration"]["nanoseconds"]) * 1e-9,
            messages=int(info["message_count"]),
        )
    except (yaml.YAMLError, KeyError, TypeError, ValueError):
        return None


@dataclass(frozen=True)
class BagCut:
    """Where a damaged bag stops.

    Attributes:
        read_s: time of the last readable message after the first one [s].
        read_messages: messages read. total_s, total_messages: from metadata.yaml (None: unknown,
            the recording was never closed). damage: one line from the recovery (file and byte).
    """

    read_s: float
    read_messages: int
    total_s: float | None
    total_messages: int | None
    damage: str

    def describe(self) -> str:
        """``bag cut at 14.2 s of 30 s: 47 % of its messages read (<damage>)``."""
        if self.total_s is not None and self.total_messages:
            share = 100.0 * self.read_messages / self.total_messages
            return (
                f"bag cut at {self.read_s:.1f} s of {self.total_s:.1f} s: {share:.0f} % of its messages "
                f"read ({self.read_messages} of {self.total_messages}; {self.damage})"
            )
        return (
            f"bag cut at {self.read_s:.1f} s: {self.read_messages} messages read (recording not closed, "
            f"its full length is unknown; {self.damage})"
        )


@dataclass
class BagMessages:
    """All readable messages of a bag and what went wrong reading them.

    Attributes:
        path: the bag. messages: in storage order. notes: one line each (repairs, damage).
        cut: where a damaged bag stops (None: read whole).
    """

    path: Path
    messages: list[RawMessage] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    cut: BagCut | None = None

    @property
    def truncated(self) -> bool:
        """Part of the bag could not be read."""
        return self.cut is not None


def _storage_files(directory: Path) -> list[Path]:
    """Storage files of a bag directory, in name order."""
    return sorted(p for p in directory.iterdir() if p.suffix in (".mcap", ".db3") and p.is_file())


def _with_rosbags(path: Path) -> list[RawMessage]:
    """All messages through rosbags' Reader (directory, .mcap or .db3); raises on any problem."""
    with Reader(path) as reader:
        return [RawMessage(c.topic, c.msgtype, int(t), bytes(d)) for c, t, d in reader.messages()]


def _check_magic(path: Path) -> None:
    """BagError unless an .mcap file starts with the mcap magic."""
    if path.suffix == ".mcap":
        with path.open("rb") as fh:
            if fh.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
                raise BagError(f"not a bag: {path} is not an mcap file (bad magic)")


def _read_file(path: Path, out: BagMessages, damaged: list[Recovery]) -> None:
    """Append one storage file's messages; a damaged mcap file goes through the recovery."""
    if path.suffix == ".db3":
        try:
            out.messages.extend(_with_rosbags(path))
        except Exception as exc:  # noqa: BLE001 - rosbags raises several types for damaged files
            raise BagError(f"unreadable bag: {path}: {one_line(exc)}") from None
        return
    rec = recover_mcap(path)
    out.messages.extend(rec.messages)
    if not rec.closed:
        damaged.append(rec)


def _cut(out: BagMessages, damaged: list[Recovery], totals: BagTotals | None) -> BagCut:
    """The cut report of a bag whose files ``damaged`` are not closed."""
    times = [m.log_time_ns for m in out.messages]
    start = totals.start_ns if totals is not None else (min(times) if times else 0)
    return BagCut(
        read_s=(max(times) - start) * 1e-9 if times else 0.0,
        read_messages=len(out.messages),
        total_s=None if totals is None else totals.duration_s,
        total_messages=None if totals is None else totals.messages,
        damage="; ".join(r.damage for r in damaged),
    )


def read_messages(path: str | Path, *, quiet: bool = False) -> BagMessages:
    """All readable serialized messages of a bag (directory or storage file) and notes on damage.

    A damaged bag is read up to its cut; ``result.cut.describe()`` says where, and is also logged as
    one warning line unless ``quiet``.

    Raises:
        BagError: missing path, not a bag, or an unreadable sqlite3 bag.
    """
    path = Path(path)
    if not path.exists():
        raise BagError(f"bag not found: {path}")
    out = BagMessages(path=path)
    if path.is_file():
        if path.suffix not in (".mcap", ".db3"):
            raise BagError(f"not a bag: {path} (expected a rosbag2 directory, .mcap or .db3 file)")
        files, totals = [path], None
    else:
        files, totals = _storage_files(path), read_totals(path)
        if not files:
            raise BagError(f"not a bag: {path} has no .mcap or .db3 storage file")
    for f in files:
        _check_magic(f)
    if path.is_dir() and totals is not None:
        try:
            out.messages = _with_rosbags(path)
            return out
        except Exception as exc:  # noqa: BLE001 - fall back to the storage files one by one
            out.notes.append(f"rosbags could not read {path.name} as a whole ({one_line(exc)})")
    elif path.is_dir():
        out.notes.append(f"{path.name} has no metadata.yaml; read its storage files directly")
    damaged: list[Recovery] = []
    for f in files:
        _read_file(f, out, damaged)
    if damaged:
        out.cut = _cut(out, damaged, totals)
        out.notes.append(out.cut.describe())
        if not quiet:
            warn(f"{path}: {out.cut.describe()}")
    return out
