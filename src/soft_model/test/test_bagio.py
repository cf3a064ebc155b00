"""soft_model.bags: write-then-read round trips in tmp dirs, damaged bags, bad input, the lab bags."""

from __future__ import annotations

import math
import os
import shutil
import struct
from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.highlevel import AnyReader

from soft_model import bags
from soft_model import conversions as cv
from soft_model.bags import BagError, ContractBagWriter, read_experiment
from soft_model.core.description import RobotDescription, six_link_description, trunk_description

T0 = 1_700_000_000_000_000_000  # ns since epoch of the first message in the synthetic bags


def _lab_data() -> Path:
    """The lab bags (never copied into the repo): $SOFT_LAB_DATA, ../shared/data/... or /work/shared/..."""
    rel = Path("data") / "caasenbrood_trunk"
    candidates = [
        Path(os.environ["SOFT_LAB_DATA"]) if os.environ.get("SOFT_LAB_DATA") else None,
        Path(__file__).resolve().parents[3].parent / "shared" / rel,
        Path("/work/shared") / rel,
    ]
    return next((c for c in candidates if c is not None and c.is_dir()), candidates[-1])


DATA = _lab_data()


def _ns(t: float) -> int:
    return T0 + int(round(t * 1e9))


def _write_synthetic(path: Path, *, storage: str = "mcap", duration: float = 1.0) -> dict[str, np.ndarray]:
    """A contract bag of the one-link trunk: pressures 100 Hz, curvatures 50 Hz, tip, imu, sim, commands."""
    desc = trunk_description()
    names = desc.joint_names()
    t_p = np.arange(0.0, duration, 0.01)
    t_q = np.arange(0.005, duration, 0.02)
    p = np.stack([1e4 * np.sin(2 * np.pi * t_p + k) for k in range(3)], axis=1)
    kx, ky = np.cos(t_q), np.sin(t_q)
    with ContractBagWriter(path, storage=storage) as bag:
        bag.write_description(desc, _ns(0.0))
        for i, t in enumerate(t_p):  # in time order, as a recorder writes
            bag.write_command(_ns(t) + 1000, p[i] + 1.0)
            bag.write_pressures(_ns(t) + 2000, p[i], variance=4.0, stamp_ns=_ns(t))
            if i % 2 or i // 2 >= len(t_q):
                continue
            j, tj = i // 2, t_q[i // 2]
            # only the curvatures are measured, message order differs from contract order
            bag.write_joint_state(
                _ns(tj) + 3000, [names[2], names[1]], [ky[j], kx[j]], [0.0, -1.0], stamp_ns=_ns(tj)
            )
            full = np.array([0.01, kx[j], ky[j]])
            bag.write_joint_state(_ns(tj) + 4000, names, full, 2 * full, topic="/sim/joint_states")
            bag.write_tip(_ns(tj) + 5000, [0.0, 0.01 * kx[j], 0.06])
            bag.write_imu(_ns(tj) + 6000, [0.0, 0.0, 0.0, 1.0], [0.1, 0.2, 0.3], [0.0, 0.0, 9.81], stamp_ns=0)
    return {"t_p": t_p, "t_q": t_q, "p": p, "kx": kx, "ky": ky}


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, np.ndarray]]:
    path = tmp_path_factory.mktemp("bags") / "synthetic"
    return path, _write_synthetic(path)


# --- round trip -------------------------------------------------------------------------------------
def test_round_trip_shapes_and_values(synthetic: tuple[Path, dict[str, np.ndarray]]) -> None:
    path, ref = synthetic
    d = read_experiment(path)
    assert d.description == trunk_description()
    assert d.t0_ns == T0 and not d.truncated and d.notes == ()
    assert d.pressures.shape == (len(ref["t_p"]), 3) and d.n_bellows == 3
    np.testing.assert_allclose(d.t_p, ref["t_p"], atol=1e-9)  # header stamps, not receive times
    np.testing.assert_allclose(d.pressures, ref["p"])
    assert d.q.shape == (len(ref["t_q"]), 3) and d.nq == 3
    np.testing.assert_allclose(d.t_q, ref["t_q"], atol=1e-9)
    assert np.isnan(d.q[:, 0]).all()
    np.testing.assert_allclose(d.q[:, 1], ref["kx"])
    np.testing.assert_allclose(d.q[:, 2], ref["ky"])
    assert d.qd is not None
    np.testing.assert_allclose(d.qd[:, 1], -1.0)
    assert d.measured_joints == ("link1_curvature_x", "link1_curvature_y")
    # optional topics
    assert d.commands is not None and d.t_cmd is not None
    np.testing.assert_allclose(d.commands, ref["p"] + 1.0)
    np.testing.assert_allclose(d.t_cmd, ref["t_p"] + 1e-6, atol=1e-9)  # receive times
    assert d.tip is not None and d.tip.shape == (len(ref["t_q"]), 3)
    assert d.imu_quat is not None and d.imu_gyro is not None and d.imu_acc is not None
    assert d.t_imu is not None
    np.testing.assert_allclose(d.t_imu, ref["t_q"] + 6e-6, atol=1e-9)  # zero stamp -> receive time
    np.testing.assert_allclose(d.imu_acc[:, 2], 9.81)
    assert d.sim_q is not None and d.sim_qd is not None and d.t_sim is not None
    np.testing.assert_allclose(d.sim_q[:, 0], 0.01)
    np.testing.assert_allclose(d.sim_qd, 2 * d.sim_q)
    assert d.topics["/joint_states"] == "sensor_msgs/msg/JointState"
    assert d.message_counts["/bellow2/pressure"] == len(ref["t_p"])
    # immutable
    with pytest.raises(ValueError):
        d.q[0, 0] = 1.0


def test_written_bag_is_a_standard_rosbag2(synthetic: tuple[Path, dict[str, np.ndarray]]) -> None:
    path, _ = synthetic
    meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    qos = {
        t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
        for t in meta["topics_with_message_count"]
    }
    latched = qos["/robot_description"]
    assert latched and latched[0]["durability"] == "transient_local" and latched[0]["depth"] == 1
    assert not qos["/joint_states"]
    with AnyReader([path], default_typestore=bags.typestore()) as reader:
        conns = [c for c in reader.connections if c.topic == "/robot_description"]
        (_, _, raw), *_ = list(reader.messages(connections=conns))
        text = reader.deserialize(raw, conns[0].msgtype).data
    assert RobotDescription.from_dict(yaml.safe_load(text)["robot"]) == trunk_description()


def test_zstd_chunks_and_custom_data(tmp_path: Path) -> None:
    path = tmp_path / "zstd"
    names = trunk_description().joint_names()
    with ContractBagWriter(path, compression="zstd", custom_data={"simulated": "true"}) as bag:
        bag.write_description(trunk_description(), _ns(0.0))
        for i in range(20000):  # > 1 MiB: several chunks
            bag.write_pressures(_ns(i * 1e-3), [float(i)] * 3)
            bag.write_joint_state(_ns(i * 1e-3), names, [0.0, 1e-3 * i, 0.0])
    meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["custom_data"] == {"simulated": "true"}
    full = read_experiment(path)
    assert full.q.shape == (20000, 3)
    np.testing.assert_allclose(full.q[:, 1], 1e-3 * np.arange(20000))
    mcap = next(path.glob("*.mcap"))
    cut = _copy_bag(path, tmp_path / "zstd_cut", cut=int(mcap.stat().st_size * 0.7))
    d = read_experiment(cut)
    assert d.truncated and 0 < d.q.shape[0] < full.q.shape[0]
    np.testing.assert_array_equal(d.q, full.q[: d.q.shape[0]])
    with pytest.raises(ValueError, match="compression"):
        ContractBagWriter(tmp_path / "x", compression="lz4")


def test_sqlite3_storage(tmp_path: Path) -> None:
    ref = _write_synthetic(tmp_path / "bag", storage="sqlite3", duration=0.2)
    d = read_experiment(tmp_path / "bag")
    np.testing.assert_allclose(d.pressures, ref["p"])
    assert any(p.suffix == ".db3" for p in (tmp_path / "bag").iterdir())


def test_description_argument_and_missing_description(tmp_path: Path) -> None:
    path = tmp_path / "nodesc"
    names = trunk_description().joint_names()
    with ContractBagWriter(path) as bag:
        for i in range(5):
            bag.write_pressures(_ns(i * 0.01), [0.0, 1.0, 2.0])
            bag.write_joint_state(_ns(i * 0.01), names, [0.0, 0.1 * i, 0.0])
    with pytest.raises(BagError, match="no robot description"):
        read_experiment(path)
    d = read_experiment(path, trunk_description())
    assert d.q.shape == (5, 3) and d.qd is None
    d2 = read_experiment(path, {"robot": trunk_description().to_dict()})
    assert d2.description == trunk_description()
    with pytest.raises(BagError, match="robot description"):
        read_experiment(path, {"robot": {"name": "x"}})


def test_model_for_another_robot_is_one_line(synthetic: tuple[Path, dict[str, np.ndarray]]) -> None:
    path, _ = synthetic
    six = six_link_description()  # the bag's /robot_description is the one-link trunk
    pattern = r"robot 'arm6' \(6 links, 18 bellows\).*robot 'trunk1' \(1 link"
    with pytest.raises(BagError, match=pattern) as exc:
        read_experiment(path, six)
    _assert_one_line(exc)


def test_missing_bellow_topic_for_a_bag_without_description(tmp_path: Path) -> None:
    path = tmp_path / "nodesc3"
    names = trunk_description().joint_names()
    with ContractBagWriter(path) as bag:
        for i in range(3):
            bag.write_pressures(_ns(i * 0.01), [1e4, 2e4, 3e4])
            bag.write_joint_state(_ns(i * 0.01), names, [0.0] * 3)
    with pytest.raises(BagError, match=r"/bellow4/pressure") as exc:
        read_experiment(path, six_link_description())  # 18 bellows: the bag has 3
    _assert_one_line(exc)


def test_unstamped_messages_use_receive_time(tmp_path: Path) -> None:
    path = tmp_path / "unstamped"
    names = trunk_description().joint_names()
    with ContractBagWriter(path) as bag:
        bag.write_description(trunk_description(), _ns(0.0))
        for i in range(4):
            stamp = 0 if i % 2 else _ns(i * 0.1 - 0.05)
            bag.write_pressures(_ns(i * 0.1), [float(i)] * 3, stamp_ns=stamp)
            bag.write_joint_state(_ns(i * 0.1), names, [0.0] * 3, stamp_ns=stamp)
    d = read_experiment(path)
    expected = [-0.05, 0.1, 0.15, 0.3]
    np.testing.assert_allclose(d.t_p, expected, atol=1e-9)
    np.testing.assert_allclose(d.t_q, expected, atol=1e-9)


def test_messages_sorted_by_stamp(tmp_path: Path) -> None:
    path = tmp_path / "unordered"
    names = trunk_description().joint_names()
    with ContractBagWriter(path) as bag:
        bag.write_description(trunk_description(), _ns(0.0))
        for i, t in enumerate([0.3, 0.1, 0.2]):
            bag.write_pressures(_ns(0.01 * i), [t] * 3, stamp_ns=_ns(t))
            bag.write_joint_state(_ns(0.01 * i), names, [t] * 3, stamp_ns=_ns(t))
    d = read_experiment(path)
    np.testing.assert_allclose(d.t_q, [0.1, 0.2, 0.3], atol=1e-9)
    np.testing.assert_allclose(d.q[:, 0], [0.1, 0.2, 0.3])
    np.testing.assert_allclose(d.pressures[:, 0], [0.1, 0.2, 0.3])


def test_bellows_on_different_times_are_interpolated(tmp_path: Path) -> None:
    path = tmp_path / "interp"
    names = trunk_description().joint_names()
    with ContractBagWriter(path) as bag:
        bag.write_description(trunk_description(), _ns(0.0))
        for i in range(11):
            t = 0.1 * i
            for k in (1, 2, 3):
                msg = bags.new_message("sensor_msgs/msg/FluidPressure")
                tk = t + (0.05 if k == 3 else 0.0)
                cv.fill_fluid_pressure(msg, 1000.0 * tk * k, t_ns=_ns(tk), frame_id=cv.bellow_frame(k))
                bag.write(cv.bellow_topic(k), msg, _ns(tk))
            bag.write_joint_state(_ns(t), names, [0.0] * 3)
    d = read_experiment(path)
    np.testing.assert_allclose(d.t_p, 0.1 * np.arange(11), atol=1e-9)
    np.testing.assert_allclose(d.pressures[1:, 2], 3000.0 * d.t_p[1:], rtol=1e-9)  # linear in time
    np.testing.assert_allclose(d.pressures[:, 1], 2000.0 * d.t_p, rtol=1e-9)


def test_invalid_commands_are_nan_rows(tmp_path: Path) -> None:
    path = tmp_path / "badcmd"
    names = trunk_description().joint_names()
    with ContractBagWriter(path) as bag:
        bag.write_description(trunk_description(), _ns(0.0))
        bag.write_pressures(_ns(0.0), [0.0] * 3)
        bag.write_joint_state(_ns(0.0), names, [0.0] * 3)
        bag.write_command(_ns(0.1), [1.0, 2.0, 3.0])
        bag.write_raw_command(_ns(0.2), [1.0, math.nan, 3.0])
        bag.write_raw_command(_ns(0.3), [1.0, 2.0])
    d = read_experiment(path)
    assert d.commands is not None
    assert np.isfinite(d.commands[0]).all() and np.isnan(d.commands[1:]).all()
    assert any("invalid /pressure/command" in n for n in d.notes)


def test_write_raw_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "raw"
    store = bags.typestore()
    names = trunk_description().joint_names()
    with ContractBagWriter(path) as bag:
        bag.write_description(trunk_description(), _ns(0.0))
        bag.write_pressures(_ns(0.0), [5.0] * 3)
        msg = cv.fill_joint_state(
            bag.new("sensor_msgs/msg/JointState"), names, [1.0, 2.0, 3.0], t_ns=_ns(0.0)
        )
        data = bytes(store.serialize_cdr(msg, "sensor_msgs/msg/JointState"))
        bag.write_raw("/joint_states", "sensor_msgs/msg/JointState", _ns(0.0), data)
        with pytest.raises(ValueError, match="already has type"):
            bag.write_raw("/joint_states", "std_msgs/msg/String", _ns(0.0), b"")
    d = read_experiment(path)
    np.testing.assert_array_equal(d.q[0], [1.0, 2.0, 3.0])


def test_new_message_defaults() -> None:
    imu = bags.new_message("sensor_msgs/msg/Imu")
    assert imu.orientation_covariance.shape == (9,) and imu.orientation_covariance.dtype == np.float64
    js = bags.new_message("sensor_msgs/msg/JointState")
    assert list(js.name) == [] and js.position.shape == (0,)
    with pytest.raises(ValueError):
        bags.new_message("nope/msg/Nope")


# --- errors -----------------------------------------------------------------------------------------
def _assert_one_line(exc: pytest.ExceptionInfo[BagError]) -> None:
    assert isinstance(exc.value, ValueError)
    assert "\n" not in str(exc.value) and str(exc.value)


def test_missing_path(tmp_path: Path) -> None:
    with pytest.raises(BagError, match="not found") as exc:
        read_experiment(tmp_path / "nothing")
    _assert_one_line(exc)


def test_not_a_bag(tmp_path: Path) -> None:
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match="not a bag") as exc:
        read_experiment(tmp_path / "empty")
    _assert_one_line(exc)
    (tmp_path / "file.txt").write_text("hello")
    with pytest.raises(BagError, match="not a bag"):
        read_experiment(tmp_path / "file.txt")
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "junk.mcap").write_bytes(b"this is not an mcap file at all")
    with pytest.raises(BagError, match="not a bag") as exc:
        read_experiment(junk)
    _assert_one_line(exc)


def test_missing_required_topics(tmp_path: Path) -> None:
    names = trunk_description().joint_names()
    no_js = tmp_path / "no_js"
    with ContractBagWriter(no_js) as bag:
        bag.write_description(trunk_description(), _ns(0.0))
        bag.write_pressures(_ns(0.0), [0.0] * 3)
    with pytest.raises(BagError, match="/joint_states") as exc:
        read_experiment(no_js)
    _assert_one_line(exc)
    no_p = tmp_path / "no_p"
    with ContractBagWriter(no_p) as bag:
        bag.write_description(trunk_description(), _ns(0.0))
        bag.write_joint_state(_ns(0.0), names, [0.0] * 3)
    with pytest.raises(BagError, match="/bellow1/pressure") as exc:
        read_experiment(no_p)
    _assert_one_line(exc)


def test_wrong_topic_type(tmp_path: Path) -> None:
    path = tmp_path / "wrongtype"
    with ContractBagWriter(path) as bag:
        msg = bags.new_message("std_msgs/msg/String")
        bag.write("/joint_states", msg, _ns(0.0))
    with pytest.raises(BagError, match="expected sensor_msgs/msg/JointState") as exc:
        read_experiment(path)
    _assert_one_line(exc)


# --- damaged bags -----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def big_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A bag of several mcap chunks (rosbags closes a chunk above 1 MiB)."""
    path = tmp_path_factory.mktemp("big") / "big"
    _write_synthetic(path, duration=40.0)
    return path


def _copy_bag(src: Path, dst: Path, *, cut: int | None = None, metadata: bool = True) -> Path:
    """Copy a bag directory, cutting its mcap file to ``cut`` bytes and/or dropping metadata.yaml."""
    dst.mkdir()
    (mcap,) = src.glob("*.mcap")
    data = mcap.read_bytes()
    (dst / mcap.name).write_bytes(data if cut is None else data[:cut])
    if metadata:
        shutil.copy(src / "metadata.yaml", dst / "metadata.yaml")
    return dst


def test_truncated_mcap_is_read_up_to_the_cut(big_bag: Path, tmp_path: Path) -> None:
    full = read_experiment(big_bag)
    size = next(big_bag.glob("*.mcap")).stat().st_size
    assert size > 2 * 2**20  # at least three chunks
    for frac in (0.35, 0.8):
        cut = _copy_bag(big_bag, tmp_path / f"cut{frac}", cut=int(size * frac))
        d = read_experiment(cut)
        assert d.truncated and d.notes
        assert 0 < d.t_q.shape[0] < full.t_q.shape[0]
        assert 0 < d.t_p.shape[0] < full.t_p.shape[0]
        n = d.t_q.shape[0]
        np.testing.assert_array_equal(d.t_q, full.t_q[:n])
        np.testing.assert_array_equal(d.q[: n - 1], full.q[: n - 1])
        # uncompressed chunks are salvaged up to the last complete message: the data end near the cut
        assert d.t_q[-1] > 0.9 * frac * full.t_q[-1]


def test_mcap_without_summary_and_metadata(big_bag: Path, tmp_path: Path) -> None:
    """Cut at the summary (the data-end record is kept): every message is there, nothing is cut."""
    full = read_experiment(big_bag)
    data = next(big_bag.glob("*.mcap")).read_bytes()
    (summary_start,) = struct.unpack_from("<Q", data, len(data) - 37 + 9)
    assert summary_start > 0
    nosum = _copy_bag(big_bag, tmp_path / "nosummary", cut=summary_start, metadata=False)
    d = read_experiment(nosum)
    assert not d.truncated and any("metadata.yaml" in n for n in d.notes)
    np.testing.assert_array_equal(d.q, full.q)
    np.testing.assert_array_equal(d.pressures, full.pressures)
    # a bare mcap file reads as well
    d2 = read_experiment(next(nosum.glob("*.mcap")))
    assert d2.t_q.shape == full.t_q.shape


def test_intact_mcap_without_metadata(big_bag: Path, tmp_path: Path) -> None:
    nometa = _copy_bag(big_bag, tmp_path / "nometa", metadata=False)
    d = read_experiment(nometa)
    full = read_experiment(big_bag)
    np.testing.assert_array_equal(d.q, full.q)
    assert not d.truncated and any("metadata.yaml" in n for n in d.notes)


def test_cut_inside_the_header_is_an_error(big_bag: Path, tmp_path: Path) -> None:
    cut = _copy_bag(big_bag, tmp_path / "tiny", cut=20)
    with pytest.raises(BagError) as exc:
        read_experiment(cut)
    _assert_one_line(exc)


# --- bad input: one line each, nothing lost (table in docs/ros_graph.md) ---------------------------
def _log_times(path: Path) -> list[int]:
    """Receive times of every message of an intact bag, read by rosbags (an independent reader)."""
    with AnyReader([path], default_typestore=bags.typestore()) as reader:
        return [t for _c, t, _d in reader.messages()]


def test_cut_bag_says_where_and_how_much(
    big_bag: Path, tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    times = np.array(sorted(_log_times(big_bag)))
    size = next(big_bag.glob("*.mcap")).stat().st_size
    cut = _copy_bag(big_bag, tmp_path / "cut_half", cut=int(size * 0.5))  # metadata.yaml kept
    with caplog.at_level("WARNING", logger="soft_model.bags"):
        got = bags.read_messages(cut)
    assert got.cut is not None
    n = len(got.messages)
    last = max(m.log_time_ns for m in got.messages)
    assert n == int(np.sum(times <= last))  # a prefix of the bag: nothing lost before the cut
    share = 100.0 * n / times.size
    span = (times[-1] - times[0]) * 1e-9
    expect = f"bag cut at {(last - times[0]) * 1e-9:.1f} s of {span:.1f} s: {share:.0f} %"
    assert got.cut.describe().startswith(expect), got.cut.describe()
    assert 30 < share < 70
    lines = [r.getMessage() for r in caplog.records]
    assert len(lines) == 1 and expect in lines[0] and "\n" not in lines[0]
    # without metadata.yaml (recorder killed) the total is unknown, and the line says so
    killed = _copy_bag(big_bag, tmp_path / "cut_killed", cut=int(size * 0.5), metadata=False)
    text = bags.read_messages(killed, quiet=True).cut.describe()  # type: ignore[union-attr]
    assert f"{n} messages read (recording not closed" in text


def _bag_with_nan_pressures(path: Path, bad: list[int], n: int = 50) -> None:
    names = trunk_description().joint_names()
    with ContractBagWriter(path) as bag:
        bag.write_description(trunk_description(), _ns(0.0))
        for i in range(n):
            p = [1e4 + i, math.nan if i in bad else 2e4 + i, 3e4 + i]
            bag.write_pressures(_ns(i * 0.01), p)
            bag.write_joint_state(_ns(i * 0.01), names, [0.0, 1.0 * i, math.nan if i == 7 else 0.0])


def test_non_finite_samples_are_dropped_with_one_warning(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    path = tmp_path / "nan"
    _bag_with_nan_pressures(path, bad=[10, 11, 30])
    with caplog.at_level("WARNING", logger="soft_model.bags"):
        d = read_experiment(path)
    msgs = [r.getMessage() for r in caplog.records]
    line = next(m for m in msgs if "/bellow2/pressure" in m)
    assert "3 non-finite samples dropped of 50 (first at 0.100, 0.110, 0.300 s)" in line
    assert any("/joint_states: 1 non-finite samples dropped of 50 (first at 0.070 s)" in m for m in msgs)
    # bellow 1's time base is kept whole; bellow 2 is interpolated over its 3 gaps (linear data: exact)
    assert d.t_p.shape == (50,) and np.isfinite(d.pressures).all()
    np.testing.assert_allclose(d.pressures[:, 1], 2e4 + np.arange(50))
    assert d.q.shape == (49, 3) and 7.0 not in d.q[:, 1]


def test_too_many_non_finite_samples_refuse_and_say_how_much(tmp_path: Path) -> None:
    path = tmp_path / "mostly_nan"
    _bag_with_nan_pressures(path, bad=list(range(40)))
    pattern = r"/bellow2/pressure: 40 of 50 samples non-finite .* only 10 \(20 %\) left"
    with pytest.raises(BagError, match=pattern) as exc:
        read_experiment(path)
    _assert_one_line(exc)


def test_unknown_joint_name_is_named_and_the_rest_kept(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    path = tmp_path / "unknown_joint"
    names = trunk_description().joint_names()
    with ContractBagWriter(path) as bag:
        bag.write_description(trunk_description(), _ns(0.0))
        for i in range(5):
            bag.write_pressures(_ns(i * 0.01), [1e4] * 3)
            bag.write_joint_state(_ns(i * 0.01), [names[1], "link1_twist"], [0.1 * i, 9.0])
    with caplog.at_level("WARNING", logger="soft_model.bags"):
        d = read_experiment(path)
    assert any("['link1_twist']" in r.getMessage() for r in caplog.records)
    np.testing.assert_allclose(d.q[:, 1], 0.1 * np.arange(5))
    assert d.measured_joints == (names[1],)


def test_kpa_pressures_detected_by_range(tmp_path: Path) -> None:
    path = tmp_path / "kpa"
    names = trunk_description().joint_names()
    with ContractBagWriter(path) as bag:
        bag.write_description(trunk_description(), _ns(0.0))
        for i in range(5):
            bag.write_pressures(_ns(i * 0.01), [20.0 + i, 40.0, 0.0])  # kPa, not Pa
            bag.write_joint_state(_ns(i * 0.01), names, [0.0] * 3)
    with pytest.raises(BagError, match=r"peaks at 40, which looks like kPa") as exc:
        read_experiment(path)
    _assert_one_line(exc)
    d = read_experiment(path, pressure_unit="kPa")
    np.testing.assert_allclose(d.pressures[:, 0], 1e3 * (20.0 + np.arange(5)))


# --- the lab bags (read in place, never copied) -----------------------------------------------------
needs_data = pytest.mark.skipif(not DATA.is_dir(), reason=f"lab data not found at {DATA}")


@needs_data
def test_lab_openloop_bag() -> None:
    d = read_experiment(DATA / "openloop_p123_first25s")
    assert d.description.n_links == 1 and d.n_bellows == 3
    assert d.pressures.shape == (6250, 3) and d.q.shape == (6250, 3)
    assert d.t_p[0] == 0.0 and d.t_q[0] == 0.0
    np.testing.assert_allclose(np.diff(d.t_p), 0.004, atol=1e-6)  # 250 Hz
    assert abs(d.t_q[-1] - 25.0) < 0.01
    assert d.measured_joints == ("link1_curvature_x", "link1_curvature_y")
    assert np.isnan(d.q[:, 0]).all() and np.isfinite(d.q[:, 1:]).all()
    assert d.qd is None and d.tip is None and d.imu_quat is None
    assert 1e4 < d.pressures.max() < 1e5  # measured gauge pressures [Pa]
    assert not d.truncated


@needs_data
def test_lab_oscillation_bag() -> None:
    d = read_experiment(DATA / "oscill_b17")
    assert d.q.shape == (601, 3) and d.pressures.shape == (601, 3)
    assert d.t_q[0] == 0.0 and abs(d.t_q[-1] - 0.6) < 1e-6
    np.testing.assert_allclose(np.diff(d.t_q), 0.001, atol=1e-6)  # 1 kHz
    # released from about 17 deg: kappa_x L ~ 0.30 rad at the start
    bend_deg = math.degrees(abs(d.q[0, 1]) * d.description.links[0].length)
    assert 12.0 < bend_deg < 22.0
    np.testing.assert_array_equal(d.pressures, 0.0)
