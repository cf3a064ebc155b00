"""soft-bag: info and reindex on synthetic bags (no ROS), record/play and SIGKILL over real DDS."""

from __future__ import annotations

import json
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

import _dds
from soft_model.tools import bag_cli

TS = get_typestore(Stores.ROS2_JAZZY)
INF = QosTime(9223372036, 854775807)
LATCHED = Qos(
    QosHistory.UNKNOWN,
    0,
    QosReliability.RELIABLE,
    QosDurability.TRANSIENT_LOCAL,
    INF,
    INF,
    QosLiveliness.AUTOMATIC,
    INF,
    False,
)


def _joint_state(i: int, t_ns: int) -> bytes:
    JS = TS.types["sensor_msgs/msg/JointState"]
    Header = TS.types["std_msgs/msg/Header"]
    Time = TS.types["builtin_interfaces/msg/Time"]
    msg = JS(
        Header(Time(t_ns // 10**9, t_ns % 10**9), ""),
        ["link1_elongation"],
        np.array([float(i)]),
        np.array([], float),
        np.array([], float),
    )
    return bytes(TS.serialize_cdr(msg, "sensor_msgs/msg/JointState"))


def _write_bag(path: Path, n: int = 101, rate: float = 100.0, chunk_size: int = 2000) -> int:
    """A bag with n JointStates at ``rate`` and one latched String, written with small chunks."""
    w = bag_cli.IncrementalWriter(path, chunk_size=chunk_size)
    t0 = 1_700_000_000_000_000_000
    desc = w.add_topic("/robot_description", "std_msgs/msg/String", [LATCHED])
    js = w.add_topic("/joint_states", "sensor_msgs/msg/JointState", [])
    w.write(
        desc, t0, bytes(TS.serialize_cdr(TS.types["std_msgs/msg/String"]("robot: {}"), "std_msgs/msg/String"))
    )
    for i in range(n):
        t = t0 + int(i * 1e9 / rate)
        w.write(js, t, _joint_state(i, t))
    w.close()
    return t0


def _positions(path: Path) -> list[float]:
    with Reader(path) as r:
        return [
            TS.deserialize_cdr(d, c.msgtype).position[0]
            for c, _t, d in r.messages()
            if c.topic == "/joint_states"
        ]


@pytest.mark.no_rclpy
def test_info_text_and_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = tmp_path / "b"
    _write_bag(bag)
    assert bag_cli.main(["info", str(bag)]) == 0
    out = capsys.readouterr().out
    assert "Duration:          1.000 s" in out
    assert "Messages:          102" in out
    line = next(x for x in out.splitlines() if "/joint_states" in x)
    assert "sensor_msgs/msg/JointState" in line and "101 msgs" in line and "100.00 Hz" in line
    assert "latched" in next(x for x in out.splitlines() if "/robot_description" in x)
    assert bag_cli.main(["info", str(bag), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["version"] == 9 and info["storage"] == "mcap" and info["messages"] == 102
    # metadata.yaml carries the ros2-bag (v9) QoS list for the latched topic
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    topic = next(
        t for t in meta["topics_with_message_count"] if t["topic_metadata"]["name"] == "/robot_description"
    )
    qos = topic["topic_metadata"]["offered_qos_profiles"]
    assert qos[0]["durability"] == "transient_local" and qos[0]["reliability"] == "reliable"
    assert qos[0]["deadline"] == {"sec": 9223372036, "nsec": 854775807}


@pytest.mark.no_rclpy
def test_info_missing_bag_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert bag_cli.main(["info", str(tmp_path / "nope")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "no such bag" in err


@pytest.mark.no_rclpy
@pytest.mark.parametrize("cut", [0.35, 0.7, 0.999])
def test_reindex_truncated_file(tmp_path: Path, cut: float) -> None:
    """A file cut anywhere (as after SIGKILL) keeps every complete chunk, in order, after reindex."""
    bag = tmp_path / "b"
    _write_bag(bag, n=400)
    mcap = next(bag.glob("*.mcap"))
    full = mcap.read_bytes()
    (bag / "metadata.yaml").unlink()
    mcap.write_bytes(full[: int(len(full) * cut)])
    with pytest.raises(bag_cli.BagCliError, match="reindex"):
        bag_cli.bag_info(bag)
    kept, _dropped = bag_cli.reindex(bag)
    pos = _positions(bag)
    assert kept == len(pos) + 1 and len(pos) > 0
    assert pos == [float(i) for i in range(len(pos))]  # a prefix, nothing lost in between
    assert len(pos) >= int(400 * cut) - 60  # chunks of 2000 B hold ~25 messages
    info = bag_cli.bag_info(bag)
    assert next(t for t in info.topics if t.topic == "/robot_description").durability == "transient_local"


@pytest.mark.no_rclpy
def test_reindex_closed_bag_is_lossless(tmp_path: Path) -> None:
    bag = tmp_path / "b"
    _write_bag(bag, n=50)
    before = _positions(bag)
    bag_cli.reindex(bag)
    assert _positions(bag) == before


# ---------------------------------------------------------------- over DDS


def _record_cmd(out: Path, *extra: str) -> list[str]:
    return [_dds.PY, "-m", "soft_model.tools.bag_cli", "record", "-o", str(out), *extra]


@pytest.mark.no_rclpy
def test_schedule_is_the_bags_timing_scaled_by_the_rate() -> None:
    t0 = 1_700_000_000_000_000_000
    stamps = [t0, t0 + 4_000_000, t0 + 12_000_001, t0 + 3_000_000_000]
    assert [bag_cli.schedule_offset_ns(t, t0, 1.0) for t in stamps] == [
        0,
        4_000_000,
        12_000_001,
        3_000_000_000,
    ]
    assert [bag_cli.schedule_offset_ns(t, t0, 2.0) for t in stamps] == [
        0,
        2_000_000,
        6_000_000,
        1_500_000_000,
    ]
    assert bag_cli.schedule_offset_ns(t0 + 3_000_000, t0, 0.5) == 6_000_000


def _check_report(report: dict, bag_stamps: list[int], t_begin: int, rate: float, topic: str) -> None:
    """What the player controls: order, stamps, schedule and a /clock that never runs back."""
    sent = [
        (tp, st, due)
        for tp, st, due in zip(report["topics"], report["stamps_ns"], report["due_ns"], strict=True)
        if tp == topic
    ]
    assert [st for _tp, st, _d in sent] == bag_stamps  # every message, in the bag's order
    assert [d for _tp, _st, d in sent] == [
        (st - t_begin) * 1_000_000 // round(rate * 1_000_000) for st in bag_stamps
    ]
    clock = report["clock_ns"]
    assert clock and all(b >= a for a, b in zip(clock, clock[1:], strict=False)), "/clock ran back"
    assert t_begin <= clock[0] and clock[-1] <= bag_stamps[-1]


def test_record_then_play_reproduces_messages_in_order_on_schedule(tmp_path: Path) -> None:
    """Record 600 messages over DDS, play them back: the same bytes in the same order, each scheduled at
    its bag time. Wall-clock accuracy depends on the machine: benchmarks/bench_replay.py measures it."""
    env = _dds.dds_env(tmp_path)
    procs = _dds.Procs(tmp_path, env)
    bag = tmp_path / "rec"
    n = 600
    try:
        rec = procs.start("record", _record_cmd(bag, "/joint_states", "/robot_description"))
        pub = procs.start("pub", [_dds.PY, str(_dds.HERE / "_dds.py"), "pattern", str(n), "0.004"])
        assert pub.wait(40) == 0, procs.log("pub")
        time.sleep(0.3)
        assert procs.stop(rec, signal.SIGTERM) == 0, procs.log("record")  # SIGTERM closes the bag too
        assert f"closed {bag}" in procs.log("record")

        with Reader(bag) as r:
            recorded = [(c.topic, t, bytes(d)) for c, t, d in r.messages()]
            start = r.start_time
        js = [(t, d) for topic, t, d in recorded if topic == "/joint_states"]
        assert len(js) == n, "recorder lost messages"
        assert sum(1 for topic, _t, _d in recorded if topic == "/robot_description") == 1

        out = tmp_path / "got.json"
        listen = procs.start(
            "listen",
            [
                _dds.PY,
                str(_dds.HERE / "_dds.py"),
                "listen",
                str(out),
                "14",
                "/joint_states:sensor_msgs/msg/JointState",
                "/robot_description:std_msgs/msg/String",
            ],
        )
        assert _dds.wait_for(lambda: "listening" in procs.log("listen"), 10)
        report = tmp_path / "play.json"
        play = procs.start(
            "play",
            [
                _dds.PY,
                "-m",
                "soft_model.tools.bag_cli",
                "play",
                str(bag),
                "--wait-for-subscribers",
                "10",
                "--delay",
                "1.0",
                "--report",
                str(report),
            ],
        )
        assert play.wait(30) == 0, procs.log("play")
        assert listen.wait(30) == 0, procs.log("listen")
    finally:
        procs.stop_all()

    got = json.loads(out.read_text())
    rx = [bytes.fromhex(h) for topic, _rt, _st, h in got if topic == "/joint_states"]
    assert rx == [d for _t, d in js], "replayed stream differs from the bag"
    assert any(topic == "/robot_description" for topic, *_ in got), "latched message not received"
    _check_report(json.loads(report.read_text()), [t for t, _d in js], start, 1.0, "/joint_states")


def test_sigkill_leaves_a_readable_bag(tmp_path: Path) -> None:
    env = _dds.dds_env(tmp_path)
    procs = _dds.Procs(tmp_path, env)
    bag = tmp_path / "killed"
    try:
        rec = procs.start("record", _record_cmd(bag, "--all", "--flush-interval", "0.25"))
        pub = procs.start("pub", [_dds.PY, str(_dds.HERE / "_dds.py"), "pattern", "2000", "0.004"])
        # let ~2 s of messages flow, then kill -9 the recorder in the middle of the stream
        assert _dds.wait_for(
            lambda: (bag / "killed.mcap").exists() and (bag / "killed.mcap").stat().st_size > 40_000, 20
        )
        t_kill = time.time_ns()
        rec.send_signal(signal.SIGKILL)
        rec.wait(5)
        pub.wait(40)
    finally:
        procs.stop_all()
        # kill -9 leaves the recorder's Fast DDS shared-memory segments behind: remove the unused ones
        fastdds = Path(_dds.PY).parent / "fastdds"
        if fastdds.exists():
            subprocess.run([str(fastdds), "shm", "clean"], capture_output=True, timeout=30, check=False)
    assert not (bag / "metadata.yaml").exists()
    assert bag_cli.main(["reindex", str(bag)]) == 0
    pos = _positions(bag)
    assert len(pos) > 200
    assert pos == [float(i) for i in range(len(pos))]  # every message up to the last flushed chunk
    with Reader(bag) as r:
        last = max(t for c, t, _d in r.messages() if c.topic == "/joint_states")
        topics = {c.topic for c in r.connections}
    assert (t_kill - last) * 1e-9 < 0.25 + 0.5  # lost at most a flush interval (+ slack)
    assert "/robot_description" in topics


def test_play_rate_start_remap_and_latched(tmp_path: Path) -> None:
    """--rate 2 halves the spacing, --start skips the first second but still sends the latched
    /robot_description (recorded before the start point), --remap renames, /clock is published."""
    bag = tmp_path / "b"
    _write_bag(bag, n=301, rate=100.0)  # 3 s of JointStates at 100 Hz
    procs = _dds.Procs(tmp_path, _dds.dds_env(tmp_path))
    out = tmp_path / "got.json"
    report = tmp_path / "play.json"
    try:
        listen = procs.start(
            "listen",
            [
                _dds.PY,
                str(_dds.HERE / "_dds.py"),
                "listen",
                str(out),
                "9",
                "/js2:sensor_msgs/msg/JointState",
                "/robot_description:std_msgs/msg/String",
                "/clock:rosgraph_msgs/msg/Clock",
            ],
        )
        assert _dds.wait_for(lambda: "listening" in procs.log("listen"), 10)
        play = procs.start(
            "play",
            [
                _dds.PY,
                "-m",
                "soft_model.tools.bag_cli",
                "play",
                str(bag),
                "--rate",
                "2",
                "--start",
                "1.0",
                "--remap",
                "/joint_states:=/js2",
                "--wait-for-subscribers",
                "10",
                "--delay",
                "1.0",
                "--report",
                str(report),
            ],
        )
        assert play.wait(30) == 0, procs.log("play")
        assert listen.wait(30) == 0, procs.log("listen")
    finally:
        procs.stop_all()
    got = json.loads(out.read_text())
    js = [
        (rt, TS.deserialize_cdr(bytes.fromhex(h), "sensor_msgs/msg/JointState").position[0])
        for topic, rt, _st, h in got
        if topic == "/js2"
    ]
    assert [p for _t, p in js] == [float(i) for i in range(100, 301)]
    # 2 s of bag at rate 2: scheduled over 1 s (what the player controls; its wall accuracy is benchmarked)
    t0 = 1_700_000_000_000_000_000  # _write_bag's start [ns]
    played = json.loads(report.read_text())
    stamps = [t0 + int(i * 1e9 / 100.0) for i in range(100, 301)]
    _check_report(played, stamps, t0 + 1_000_000_000, 2.0, "/js2")
    assert played["due_ns"][-1] == 1_000_000_000
    assert sum(1 for topic, *_ in got if topic == "/robot_description") == 1
    clocks = [
        TS.deserialize_cdr(bytes.fromhex(h), "rosgraph_msgs/msg/Clock").clock
        for topic, _rt, _st, h in got
        if topic == "/clock"
    ]
    assert len(clocks) > 50
    t0 = 1_700_000_000  # _write_bag's start [s]
    assert all(t0 + 0.9 <= c.sec + c.nanosec * 1e-9 <= t0 + 3.1 for c in clocks)
