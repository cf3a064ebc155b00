"""``soft-bag``: record, play, inspect and repair rosbag2 (mcap) bags without ros2cli.

Subcommands::

    soft-bag record -o DIR TOPIC [TOPIC ...] | --all [--exclude REGEX] [--chunk-size B] [--flush-interval S]
    soft-bag play BAG [--rate R] [--loop] [--start SEC] [--remap FROM:=TO ...] [--topics T ...] [--clock HZ]
    soft-bag info BAG [--json]
    soft-bag reindex BAG            # make a bag readable after the recorder was killed (SIGKILL, power loss)

Recording subscribes with ``raw=True`` and stores the serialized CDR bytes as they arrive with the
DDS receive time (ns since the epoch) as the bag timestamp; nothing is decoded. The bag is a rosbag2
directory in metadata version 9 (Jazzy) with one mcap file written by the ``rosbags`` Writer. The
mcap is written incrementally: the pending chunk is closed and flushed to the file every
``--flush-interval`` seconds (default 0.5 s) or when it exceeds ``--chunk-size`` bytes (default
256 KiB). SIGINT/SIGTERM close the bag (mcap summary, footer and ``metadata.yaml``). After SIGKILL
the file has every flushed chunk but no footer and no ``metadata.yaml``; ``soft-bag reindex BAG``
scans the chunks, drops an incomplete tail and rewrites a closed bag with ``metadata.yaml``.

QoS: the recorder asks for reliable / transient-local only when every publisher offers it (as
rosbag2 does) and stores the publishers' offered profiles in ``offered_qos_profiles`` (the v9 YAML
list of ``ros2 bag``). ``play`` offers the recorded profile, so ``/robot_description``
(transient local) is latched again for late subscribers.

rclpy is imported inside ``record`` and ``play`` only: ``info`` and ``reindex`` work without ROS.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import importlib.util
import json
import os
import re
import shutil
import sys
import time
from collections import deque
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from soft_model.bags import BagError, IncrementalWriter, recover_mcap
from soft_model.bags.reader import read_messages
from soft_model.bags.writer import DEFAULT_CHUNK_SIZE

DEFAULT_FLUSH_INTERVAL = 0.5


class BagCliError(RuntimeError):
    """A user-facing error: printed as one line, exit status 2."""


# ----------------------------------------------------------------------------------------------
# helpers shared by the subcommands
# ----------------------------------------------------------------------------------------------


def _msg_class(msgtype: str) -> Any:
    """The rclpy message class of ``pkg/msg/Name`` (imports ``pkg.msg``)."""
    pkg, kind, name = msgtype.split("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ImportError, AttributeError) as exc:
        raise BagCliError(
            f"message type {msgtype}: python module {pkg}.{kind} not importable ({exc})"
        ) from None


def _open_reader(path: Path) -> Any:
    """An opened rosbags Reader, or a one-line BagCliError saying where a damaged bag was cut and how
    to repair a killed recording."""
    from rosbags.rosbag2 import Reader

    if not path.exists():
        raise BagCliError(f"{path}: no such bag")
    try:
        reader = Reader(path)
        reader.open()
    except Exception as exc:  # noqa: BLE001 - rosbags raises several types; one line for the user
        try:
            got = read_messages(path, quiet=True)
        except BagError as err:
            raise BagCliError(f"{path}: cannot read bag: {err}") from None
        if got.cut is None and not path.is_dir():
            raise BagCliError(f"{path}: cannot read bag: {exc}") from None
        what = got.cut.describe() if got.cut is not None else "no metadata.yaml"
        hint = f" (recording not closed? run: soft-bag reindex {path})" if path.is_dir() else ""
        raise BagCliError(f"{path}: {what}{hint}") from None
    return reader


def _rosbags_qos_from_rclpy(profile: Any) -> Any:
    """rosbags ``Qos`` of an rclpy ``QoSProfile`` (as offered by a publisher, from the graph)."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    def enum(cls: Any, value: Any) -> Any:
        try:
            return cls(int(value))
        except (ValueError, TypeError):
            return cls.UNKNOWN

    def dur(d: Any) -> Any:
        ns = int(getattr(d, "nanoseconds", 0))
        return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)

    return Qos(
        enum(QosHistory, profile.history),
        int(profile.depth),
        enum(QosReliability, profile.reliability),
        enum(QosDurability, profile.durability),
        dur(profile.deadline),
        dur(profile.lifespan),
        enum(QosLiveliness, profile.liveliness),
        dur(profile.liveliness_lease_duration),
        bool(profile.avoid_ros_namespace_conventions),
    )


def _all_offer(qos_list: Sequence[Any], attr: str, name: str) -> bool:
    """True if every recorded/offered profile has ``attr`` equal to the enum member ``name``."""
    return bool(qos_list) and all(getattr(q, attr).name == name for q in qos_list)


# ----------------------------------------------------------------------------------------------
# record
# ----------------------------------------------------------------------------------------------


class RecorderTf:
    """The recorder's derived TF (:mod:`soft_model.bags.tf_derive`): writes what the deriver returns
    on its own ``/tf`` / ``/tf_static`` connections, until a live ``/tf`` topic is discovered."""

    def __init__(self, bag: IncrementalWriter, enabled: bool) -> None:
        from soft_model.bags.tf_derive import TfDeriver

        self.bag = bag
        self.deriver = TfDeriver() if enabled else None
        self.connections: dict[str, Any] = {}

    def live_topic(self, topic: str) -> None:
        """A topic was discovered on DDS: a live /tf or /tf_static ends the derivation."""
        if self.deriver is None or topic not in ("/tf", "/tf_static") or not self.deriver.active:
            return
        if importlib.util.find_spec("tf2_msgs") is not None:  # else the live topic cannot be recorded
            self.deriver.stop()
            print(f"soft-bag: {topic} is published: recording it instead of deriving TF", file=sys.stderr)

    def feed(self, topic: str, data: bytes, t_ns: int) -> None:
        """Offer one recorded message to the deriver; store the TF messages it returns."""
        if self.deriver is None:
            return
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        from soft_model.bags.tf_derive import TF_TYPE

        for m in self.deriver.feed(topic, data, t_ns):
            if m.topic not in self.connections:
                qos = QoSProfile(depth=1 if m.topic == "/tf_static" else 100)
                qos.reliability = ReliabilityPolicy.RELIABLE
                if m.topic == "/tf_static":
                    qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
                offered = [_rosbags_qos_from_rclpy(qos)]
                self.connections[m.topic] = self.bag.add_topic(m.topic, TF_TYPE, offered)
            self.bag.write(self.connections[m.topic], m.t_ns, m.data)


def _record(args: argparse.Namespace) -> int:
    """Run the recorder until SIGINT/SIGTERM (or ``--duration``); returns the exit status."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    if not args.all and not args.topics:
        raise BagCliError("record: give TOPIC ... or --all")
    out = Path(args.output) if args.output else Path(time.strftime("rosbag2_%Y_%m_%d-%H_%M_%S"))
    if out.exists():
        raise BagCliError(f"record: {out} exists already, not overwriting")
    exclude = re.compile(args.exclude) if args.exclude else None

    rclpy.init(args=["--ros-args", "-r", f"__node:={args.node_name}"])
    node = rclpy.create_node(args.node_name)
    bag = IncrementalWriter(out, chunk_size=args.chunk_size, fsync=args.fsync)
    subs: dict[str, Any] = {}
    tf = RecorderTf(bag, enabled=args.all)  # --all: /tf from /joint_states while no node publishes it
    wanted = set(args.topics or [])
    log = node.get_logger()

    def subscribe(topic: str, msgtype: str) -> None:
        infos = node.get_publishers_info_by_topic(topic)
        offered = [_rosbags_qos_from_rclpy(i.qos_profile) for i in infos if i.topic_type == msgtype]
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=args.depth)
        qos.reliability = (
            ReliabilityPolicy.RELIABLE
            if _all_offer(offered, "reliability", "RELIABLE")
            else ReliabilityPolicy.BEST_EFFORT
        )
        qos.durability = (
            DurabilityPolicy.TRANSIENT_LOCAL
            if _all_offer(offered, "durability", "TRANSIENT_LOCAL")
            else DurabilityPolicy.VOLATILE
        )
        try:
            cls = _msg_class(msgtype)
            conn = tf.connections.get(topic) or bag.add_topic(topic, msgtype, offered)
        except (BagCliError, BagError) as exc:
            log.warning(f"not recording {topic}: {exc}")
            subs[topic] = None
            return

        def callback(data: bytes, info: dict) -> None:
            stamp = info.get("received_timestamp") or time.time_ns()
            bag.write(conn, int(stamp), data)
            tf.feed(topic, data, int(stamp))

        subs[topic] = node.create_subscription(cls, topic, callback, qos, raw=True)
        log.info(
            f"recording {topic} [{msgtype}] ({qos.reliability.name.lower()}, {qos.durability.name.lower()})"
        )

    def discover() -> None:
        for topic, types in node.get_topic_names_and_types():
            if topic in subs or not types:
                continue
            if args.all:
                if exclude is not None and exclude.search(topic):
                    continue
                if not args.include_hidden and any(part.startswith("_") for part in topic.split("/")):
                    continue
            elif topic not in wanted:
                continue
            if not node.get_publishers_info_by_topic(topic):
                continue  # only subscribers so far: wait for a publisher to know its QoS
            if len(types) > 1:
                log.warning(f"{topic} has several types {types}: recording {types[0]}")
            tf.live_topic(topic)
            subscribe(topic, types[0])

    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor()
    executor.add_node(node)
    discover()
    node.create_timer(args.discovery_interval, discover)
    node.create_timer(args.flush_interval, bag.flush)
    deadline = time.monotonic() + args.duration if args.duration else None
    status = 0
    print(f"soft-bag: recording to {out}", file=sys.stderr, flush=True)
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
            if deadline is not None and time.monotonic() >= deadline:
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        bag.close()
        node.destroy_node()
        rclpy.try_shutdown()
        missing = sorted(t for t in wanted if t not in subs)
        print(
            f"soft-bag: closed {out}: {bag.count} messages"
            + (f"; never saw a publisher on {', '.join(missing)}" if missing else ""),
            file=sys.stderr,
            flush=True,
        )
    return status


# ----------------------------------------------------------------------------------------------
# play
# ----------------------------------------------------------------------------------------------


def _parse_remaps(items: Sequence[str]) -> dict[str, str]:
    """``FROM:=TO`` strings -> {FROM: TO}."""
    out = {}
    for item in items:
        if ":=" not in item:
            raise BagCliError(f"--remap {item!r}: expected FROM:=TO")
        src, dst = item.split(":=", 1)
        out[src] = dst
    return out


def _sleep_until(target_ns: int, spin_ns: int = 150_000) -> None:
    """Sleep, then spin for the last ``spin_ns`` [ns], until ``time.monotonic_ns() >= target_ns``.

    ``time.sleep`` overshoots by ~0.1 ms here; a short spin keeps the error near 0.05 ms without
    holding a core (which, on a 2-core machine, delays the subscribers' receive threads).
    """
    while True:
        dt = target_ns - time.monotonic_ns()
        if dt <= 0:
            return
        if dt > spin_ns:
            time.sleep(min((dt - spin_ns) * 1e-9, 0.05))


class _ReadAhead:
    """Messages of a bag iterator, read ahead while the player waits for the next message's time.

    Reading a bag decompresses a whole chunk at a time (milliseconds for the default chunk size); done
    right before a message is due, that would make it late. ``fill`` reads while there is slack.
    """

    def __init__(self, it: Iterator[Any], depth: int = 2000) -> None:
        self._it = it
        self._buf: deque[Any] = deque()
        self._depth = depth
        self._done = False

    def fill(self, until_ns: int, margin_ns: int = 2_000_000) -> None:
        """Read ahead while ``time.monotonic_ns() < until_ns - margin_ns`` and the buffer is not full."""
        while not self._done and len(self._buf) < self._depth and time.monotonic_ns() < until_ns - margin_ns:
            try:
                self._buf.append(next(self._it))
            except StopIteration:
                self._done = True

    def __iter__(self) -> _ReadAhead:
        return self

    def __next__(self) -> Any:
        if not self._buf:
            if self._done:
                raise StopIteration
            try:
                return next(self._it)
            except StopIteration:
                self._done = True
                raise
        return self._buf.popleft()



def _set_realtime(priority: int, node: Any) -> None:
    """SCHED_FIFO at ``priority`` for this process (needs CAP_SYS_NICE / rtprio limits); warns if refused."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, AttributeError) as exc:
        node.get_logger().warning(f"--rt-priority {priority}: not permitted ({exc}); normal priority")


def schedule_offset_ns(stamp_ns: int, begin_ns: int, rate: float) -> int:
    """When the player sends a message: ``(stamp - begin) / rate`` after its start [ns] (integer).

    The player's whole timing contract: the bag's relative timing, scaled by ``1 / rate``, from the
    ``--start`` point. What the machine then adds (sleep overshoot, scheduler stalls) is measured by
    ``benchmarks/bench_replay.py``.
    """
    return (int(stamp_ns) - int(begin_ns)) * 1_000_000 // int(round(rate * 1_000_000))


@dataclass
class PlayReport:
    """What the player did, message by message (``soft-bag play --report FILE`` writes it as JSON).

    Attributes:
        topics, stamps_ns: topic (as published, after remapping) and bag time [ns] of each message.
        due_ns: its scheduled offset from the start of the playback [ns] (:func:`schedule_offset_ns`).
        sent_ns: when it was handed to DDS, offset from the start [ns] (wall clock: for benchmarks).
        clock_ns: every /clock value published [ns].
    """

    topics: list[str] = field(default_factory=list)
    stamps_ns: list[int] = field(default_factory=list)
    due_ns: list[int] = field(default_factory=list)
    sent_ns: list[int] = field(default_factory=list)
    clock_ns: list[int] = field(default_factory=list)

    def write(self, path: Path) -> None:
        """JSON with the lists above."""
        path.write_text(json.dumps(self.__dict__))


def _play(args: argparse.Namespace) -> int:
    """Publish the bag's messages with their original timing; returns the exit status."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    if args.rate <= 0:
        raise BagCliError(f"--rate {args.rate}: expected > 0")
    remap = _parse_remaps(args.remap)
    reader = _open_reader(Path(args.bag))
    conns = [c for c in reader.connections if not args.topics or c.topic in args.topics]
    if not conns:
        raise BagCliError(f"{args.bag}: no topics to play")

    rclpy.init(args=["--ros-args", "-r", f"__node:={args.node_name}"])
    node = rclpy.create_node(args.node_name)
    pubs: dict[int, Any] = {}
    latched: set[int] = set()
    for c in conns:
        offered = list(getattr(c.ext, "offered_qos_profiles", []) or [])
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10)
        qos.reliability = (
            ReliabilityPolicy.BEST_EFFORT
            if _all_offer(offered, "reliability", "BEST_EFFORT")
            else ReliabilityPolicy.RELIABLE
        )
        if _all_offer(offered, "durability", "TRANSIENT_LOCAL"):
            qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
            latched.add(c.id)
        pubs[c.id] = node.create_publisher(_msg_class(c.msgtype), remap.get(c.topic, c.topic), qos)
    from rosgraph_msgs.msg import Clock

    clock_pub = None
    if args.clock > 0:
        clock_pub = node.create_publisher(Clock, "/clock", 10)

    t_begin = reader.start_time + int(round(args.start * 1e9))
    if args.wait_for_subscribers > 0:
        t_end_wait = time.monotonic() + args.wait_for_subscribers
        waited = [
            p for cid, p in pubs.items() if cid not in latched
        ]  # latched ones reach late joiners anyway
        while time.monotonic() < t_end_wait and any(p.get_subscription_count() == 0 for p in waited):
            time.sleep(0.05)
    if args.delay > 0:
        time.sleep(args.delay)

    if args.rt_priority > 0:
        _set_realtime(args.rt_priority, node)
    clock_period = int(1e9 / args.clock) if args.clock > 0 else 0
    published = 0
    report = PlayReport()

    from soft_model.conversions import fill_clock

    def publish_clock(bag_ns: int) -> None:
        clock_pub.publish(fill_clock(Clock(), int(bag_ns)))
        if args.report:
            report.clock_ns.append(int(bag_ns))

    try:
        while True:
            # latched messages recorded before the start point are sent at once (late-joiner semantics)
            if args.start > 0 and latched:
                last: dict[int, bytes] = {}
                for c, _ts, data in reader.messages(
                    connections=[c for c in conns if c.id in latched], stop=t_begin
                ):
                    last[c.id] = bytes(data)
                for cid, data in last.items():
                    pubs[cid].publish(data)
            msgs = _ReadAhead(reader.messages(connections=conns, start=t_begin))
            msgs.fill(time.monotonic_ns() + 50_000_000)  # the first chunk before the clock starts
            # no garbage collection while playing: a full collection stalls the loop for milliseconds
            gc.collect()
            gc.disable()
            wall0 = time.monotonic_ns()
            next_clock = wall0
            for c, ts, data in msgs:
                due = schedule_offset_ns(ts, t_begin, args.rate)
                target = wall0 + due
                while clock_pub is not None and next_clock < target:
                    msgs.fill(next_clock)
                    _sleep_until(next_clock)
                    # the scheduled bag time of this tick (not the wall clock's): /clock never runs back
                    publish_clock(t_begin + int((next_clock - wall0) * args.rate))
                    next_clock += clock_period
                msgs.fill(target)
                _sleep_until(target)
                if not rclpy.ok():
                    raise ExternalShutdownException()
                pubs[c.id].publish(bytes(data))
                published += 1
                if args.report:
                    report.sent_ns.append(time.monotonic_ns() - wall0)
                    report.topics.append(remap.get(c.topic, c.topic))
                    report.stamps_ns.append(int(ts))
                    report.due_ns.append(due)
                if clock_pub is not None and time.monotonic_ns() >= next_clock:
                    publish_clock(ts)
                    next_clock += clock_period
            if not args.loop:
                break
        time.sleep(args.linger)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        gc.enable()
        reader.close()
        node.destroy_node()
        rclpy.try_shutdown()
        if args.report:
            report.write(Path(args.report))
        print(f"soft-bag: played {published} messages", file=sys.stderr, flush=True)
    return 0


# ----------------------------------------------------------------------------------------------
# info
# ----------------------------------------------------------------------------------------------


@dataclass
class TopicStats:
    """Per-topic figures of a bag.

    Attributes:
        topic, msgtype: name and type.
        count: messages.
        first_ns, last_ns: first/last bag timestamp [ns since epoch].
        durability: "transient_local" when every recorded publisher offered it, else "volatile".
    """

    topic: str
    msgtype: str
    count: int = 0
    first_ns: int = 0
    last_ns: int = 0
    durability: str = "volatile"

    @property
    def rate_hz(self) -> float:
        """Mean rate (count - 1) / (last - first) [Hz]; 0 with fewer than two messages."""
        span = (self.last_ns - self.first_ns) * 1e-9
        return (self.count - 1) / span if self.count > 1 and span > 0 else 0.0


@dataclass
class BagInfo:
    """What ``soft-bag info`` prints.

    Attributes:
        path: bag directory.
        storage: storage identifier (mcap/sqlite3). version: metadata version.
        start_ns, end_ns: first and last message time [ns since epoch]. count: messages.
        size_bytes: size of the storage files [B]. topics: per-topic stats.
    """

    path: str
    storage: str
    version: int
    start_ns: int
    end_ns: int
    count: int
    size_bytes: int
    topics: list[TopicStats] = field(default_factory=list)

    @property
    def duration_s(self) -> float:
        """end - start [s]."""
        return max(0, self.end_ns - self.start_ns) * 1e-9

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict (times in seconds since epoch, durations in s, rates in Hz)."""
        return {
            "path": self.path,
            "storage": self.storage,
            "version": self.version,
            "start": self.start_ns * 1e-9,
            "end": self.end_ns * 1e-9,
            "duration": self.duration_s,
            "messages": self.count,
            "size_bytes": self.size_bytes,
            "topics": [
                {
                    "name": t.topic,
                    "type": t.msgtype,
                    "count": t.count,
                    "rate_hz": t.rate_hz,
                    "durability": t.durability,
                }
                for t in self.topics
            ],
        }


def bag_info(path: Path | str) -> BagInfo:
    """Read a bag's metadata and one pass over its timestamps (no decoding)."""
    path = Path(path)
    reader = _open_reader(path)
    try:
        stats: dict[int, TopicStats] = {}
        for c in reader.connections:
            offered = list(getattr(c.ext, "offered_qos_profiles", []) or [])
            dur = "transient_local" if _all_offer(offered, "durability", "TRANSIENT_LOCAL") else "volatile"
            stats[c.id] = TopicStats(c.topic, c.msgtype, durability=dur)
        first, last = None, None
        for c, ts, _data in reader.messages():
            s = stats[c.id]
            if s.count == 0:
                s.first_ns = ts
            s.last_ns = ts
            s.count += 1
            first = ts if first is None else min(first, ts)
            last = ts if last is None else max(last, ts)
        files = (
            [p for p in path.iterdir() if p.suffix in (".mcap", ".db3", ".zstd")] if path.is_dir() else [path]
        )
        import yaml

        meta = (yaml.safe_load((path / "metadata.yaml").read_text()) or {}).get(
            "rosbag2_bagfile_information", {}
        )
        return BagInfo(
            path=str(path),
            storage=str(meta.get("storage_identifier", "")),
            version=int(meta.get("version", 0)),
            start_ns=first or 0,
            end_ns=last or 0,
            count=sum(s.count for s in stats.values()),
            size_bytes=sum(p.stat().st_size for p in files),
            topics=sorted(stats.values(), key=lambda s: s.topic),
        )
    finally:
        reader.close()


def format_info(info: BagInfo) -> str:
    """Text in the spirit of ``ros2 bag info``."""

    def stamp(ns: int) -> str:
        return time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime(ns * 1e-9)) + f".{ns % 1_000_000_000:09d} UTC"

    lines = [
        f"Files:             {info.path}",
        f"Bag size:          {info.size_bytes / 1e6:.3f} MB",
        f"Storage id:        {info.storage}   (metadata version {info.version})",
        f"Duration:          {info.duration_s:.3f} s",
        f"Start:             {stamp(info.start_ns)}",
        f"End:               {stamp(info.end_ns)}",
        f"Messages:          {info.count}",
        "Topics:",
    ]
    width = max((len(t.topic) for t in info.topics), default=5)
    twidth = max((len(t.msgtype) for t in info.topics), default=4)
    for t in info.topics:
        latched = "  latched" if t.durability == "transient_local" else ""
        lines.append(
            f"  {t.topic:<{width}}  {t.msgtype:<{twidth}}  {t.count:>8d} msgs  {t.rate_hz:9.2f} Hz{latched}"
        )
    return "\n".join(lines)


# ----------------------------------------------------------------------------------------------
# reindex (repair after SIGKILL)
# ----------------------------------------------------------------------------------------------


def reindex(bag: Path | str) -> tuple[int, int]:
    """Rewrite a bag directory as a closed bag (mcap with summary + ``metadata.yaml``).

    Works on a recording that was killed (no footer, no metadata.yaml): the file is read by the one
    recovery of :mod:`soft_model.bags.recovery` (the ``mcap`` library's stream reader), so every
    complete chunk is kept and the incomplete tail is dropped. The messages are copied byte for byte
    with their timestamps; topics, types, definitions and offered QoS come from the mcap's channels.

    Returns:
        (messages kept, bytes of the incomplete tail dropped).
    """
    from rosbags.rosbag2.metadata import parse_qos

    bag = Path(bag)
    mcaps = sorted(bag.glob("*.mcap")) if bag.is_dir() else []
    if len(mcaps) != 1:
        raise BagCliError(f"{bag}: expected one .mcap file in the bag directory, found {len(mcaps)}")
    rec = recover_mcap(mcaps[0])
    tmp_parent = bag.parent / f".{bag.name}.reindex-{os.getpid()}"
    if tmp_parent.exists():
        shutil.rmtree(tmp_parent)
    tmp_parent.mkdir()
    tmp = tmp_parent / bag.name
    try:
        writer = IncrementalWriter(tmp, chunk_size=1 << 20)
        conns: dict[str, Any] = {}
        for ch in rec.channels.values():
            if ch.topic in conns:
                continue
            if not ch.msgtype:
                raise BagCliError(f"{bag}: the schema of {ch.topic} was lost: cannot rewrite it")
            conns[ch.topic] = writer.add_topic(
                ch.topic, ch.msgtype, parse_qos(ch.metadata.get("offered_qos_profiles", "")), msgdef=ch.msgdef
            )
        for m in sorted(rec.messages, key=lambda m: m.log_time_ns):
            writer.write(conns[m.topic], m.log_time_ns, m.data)
        writer.close()
        new_mcap = tmp / f"{tmp.name}.mcap"
        os.replace(new_mcap, mcaps[0].with_name(new_mcap.name))
        if mcaps[0].name != new_mcap.name:
            mcaps[0].unlink()
        os.replace(tmp / "metadata.yaml", bag / "metadata.yaml")
    finally:
        shutil.rmtree(tmp_parent, ignore_errors=True)
    return len(rec.messages), rec.dropped_bytes


# ----------------------------------------------------------------------------------------------
# command line
# ----------------------------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    """The ``soft-bag`` argument parser."""
    p = argparse.ArgumentParser(
        prog="soft-bag",
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = p.add_subparsers(dest="cmd", required=True)

    r = sub.add_parser("record", help="record topics into an mcap bag")
    r.add_argument("topics", nargs="*", metavar="TOPIC")
    r.add_argument("-o", "--output", help="bag directory to create (default rosbag2_<date>-<time>)")
    r.add_argument("-a", "--all", action="store_true", help="record every topic, discovering new ones")
    r.add_argument("--exclude", help="with --all: skip topics matching this regular expression")
    r.add_argument("--include-hidden", action="store_true", help="with --all: also hidden topics (/_...)")
    r.add_argument(
        "--chunk-size", type=int, default=DEFAULT_CHUNK_SIZE, help="close a chunk above this size [B]"
    )
    r.add_argument(
        "--flush-interval",
        type=float,
        default=DEFAULT_FLUSH_INTERVAL,
        help="close and flush the pending chunk at this period [s]",
    )
    r.add_argument("--fsync", action="store_true", help="fsync after every flush")
    r.add_argument("--discovery-interval", type=float, default=0.5, help="topic discovery period [s]")
    r.add_argument("--depth", type=int, default=1000, help="subscription queue depth")
    r.add_argument(
        "--duration", type=float, default=0.0, help="stop after this many seconds (0: until signalled)"
    )
    r.add_argument("--node-name", default="soft_bag_recorder")

    pl = sub.add_parser("play", help="play a bag with its original timing")
    pl.add_argument("bag", metavar="BAG")
    pl.add_argument("-r", "--rate", type=float, default=1.0, help="playback speed factor")
    pl.add_argument("-l", "--loop", action="store_true", help="play again and again")
    pl.add_argument(
        "--start", type=float, default=0.0, help="start this many seconds after the bag's first message"
    )
    pl.add_argument("--remap", action="append", default=[], metavar="FROM:=TO", help="publish FROM as TO")
    pl.add_argument("--topics", nargs="+", help="play only these topics (recorded names)")
    pl.add_argument("--clock", type=float, default=100.0, help="publish /clock at this rate [Hz] (0: off)")
    pl.add_argument("--delay", type=float, default=0.0, help="wait this long after creating publishers [s]")
    pl.add_argument(
        "--wait-for-subscribers",
        type=float,
        default=0.0,
        metavar="TIMEOUT",
        help="wait up to TIMEOUT s until every (non-latched) topic has a subscriber",
    )
    pl.add_argument(
        "--linger", type=float, default=0.3, help="keep publishers alive after the last message [s]"
    )
    pl.add_argument(
        "--report", metavar="FILE", help="write what was played (topic, bag time, due/sent offsets) as JSON"
    )
    pl.add_argument(
        "--rt-priority",
        type=int,
        default=0,
        metavar="N",
        help="play with SCHED_FIFO priority N (1-99; needs rtprio rights): on time on a loaded machine",
    )
    pl.add_argument("--node-name", default="soft_bag_player")

    i = sub.add_parser("info", help="duration, topics, types, counts and rates of a bag")
    i.add_argument("bag", metavar="BAG")
    i.add_argument("--json", action="store_true", help="print JSON instead of text")

    x = sub.add_parser(
        "reindex", help="repair a bag whose recorder was killed (rebuild summary and metadata.yaml)"
    )
    x.add_argument("bag", metavar="BAG")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``soft-bag``; returns the exit status (2 with a one-line message on errors)."""
    args = build_parser().parse_args(argv)
    try:
        if args.cmd == "record":
            return _record(args)
        if args.cmd == "play":
            return _play(args)
        if args.cmd == "info":
            info = bag_info(args.bag)
            print(json.dumps(info.to_json(), indent=2) if args.json else format_info(info))
            return 0
        if args.cmd == "reindex":
            kept, dropped = reindex(args.bag)
            print(f"soft-bag: {args.bag}: {kept} messages kept, {dropped} bytes of incomplete tail dropped")
            return 0
    except (BagCliError, BagError) as exc:
        print(f"soft-bag: {exc}", file=sys.stderr)
        return 2
    return 2


if __name__ == "__main__":
    sys.exit(main())
