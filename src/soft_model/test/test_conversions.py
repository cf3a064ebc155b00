"""soft_model.conversions on rosbags typestore messages AND rclpy messages (same function, both kinds).

This test file may import message packages and rclpy; conversions.py itself must not (checked below).
"""

from __future__ import annotations

import ast
import importlib
import math
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from soft_model import conversions as cv
from soft_model.bags import deserialize, new_message
from soft_model.core.description import six_link_description, trunk_description

MakeMsg = Callable[[str], Any]


def _rclpy_message(msgtype: str) -> Any:
    """A default rclpy message object for ``pkg/msg/Name``."""
    pkg, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)()


@pytest.fixture(params=["rosbags", "rclpy"])
def make(request: pytest.FixtureRequest) -> MakeMsg:
    """Factory of empty messages of one kind: rosbags dataclasses or rclpy message objects."""
    if request.param == "rosbags":
        return lambda msgtype: new_message(msgtype)
    return _rclpy_message


# --- stamps -----------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "t_ns", [0, 1, 999_999_999, 1_000_000_000, 1_700_000_000_123_456_789, -1, -1_500_000_000]
)
def test_stamp_round_trip(make: MakeMsg, t_ns: int) -> None:
    msg = make("std_msgs/msg/Header")
    cv.fill_stamp(msg.stamp, t_ns)
    assert 0 <= msg.stamp.nanosec < cv.NS_PER_S
    assert cv.stamp_to_ns(msg.stamp) == t_ns


def test_stamp_out_of_range() -> None:
    with pytest.raises(ValueError, match="int32"):
        cv.ns_to_sec_nanosec(2**31 * cv.NS_PER_S)


def test_seconds_helpers() -> None:
    assert cv.s_to_ns(1.5) == 1_500_000_000
    assert cv.ns_to_s(2_500_000_000) == 2.5
    np.testing.assert_allclose(cv.ns_to_s(np.array([0, 500_000_000])), [0.0, 0.5])
    with pytest.raises(ValueError):
        cv.s_to_ns(math.nan)


def test_fill_header_and_clock(make: MakeMsg) -> None:
    hdr = cv.fill_header(make("std_msgs/msg/Header"), 42, "soft_base")
    assert cv.stamp_to_ns(hdr.stamp) == 42 and hdr.frame_id == "soft_base"
    cv.fill_header(hdr, None, None)  # leaves both unchanged
    assert cv.stamp_to_ns(hdr.stamp) == 42 and hdr.frame_id == "soft_base"
    clock = cv.fill_clock(make("rosgraph_msgs/msg/Clock"), 3 * cv.NS_PER_S + 7)
    assert cv.stamp_to_ns(clock.clock) == 3 * cv.NS_PER_S + 7


# --- names ------------------------------------------------------------------------------------------
def test_contract_joint_names_match_description() -> None:
    for desc in (trunk_description(), six_link_description()):
        assert cv.contract_joint_names(desc.n_links) == desc.joint_names()
    assert cv.bellow_topic(2) == "/bellow2/pressure" and cv.bellow_frame(3) == "bellow3"
    with pytest.raises(ValueError):
        cv.contract_joint_names(0)


# --- JointState -------------------------------------------------------------------------------------
def test_joint_state_round_trip(make: MakeMsg) -> None:
    names = cv.contract_joint_names(2)
    q = np.arange(6.0) * 0.1
    qd = -np.arange(6.0)
    msg = cv.fill_joint_state(make("sensor_msgs/msg/JointState"), names, q, qd, t_ns=5, frame_id="")
    got_names, pos, vel = cv.joint_state_to_arrays(msg)
    assert got_names == names
    np.testing.assert_array_equal(pos, q)
    assert vel is not None
    np.testing.assert_array_equal(vel, qd)
    assert cv.header_stamp_ns(msg) == 5


def test_joint_state_subset_maps_onto_contract_order(make: MakeMsg) -> None:
    names = cv.contract_joint_names(1)
    # message order differs from contract order, carries an unknown joint, no elongation
    msg = cv.fill_joint_state(
        make("sensor_msgs/msg/JointState"),
        ["link1_curvature_y", "other_joint", "link1_curvature_x"],
        [2.0, 99.0, 1.0],
        [0.2, 9.9, 0.1],
    )
    q, qd = cv.joint_state_to_q(msg, names)
    assert math.isnan(q[0]) and math.isnan(qd[0])
    np.testing.assert_array_equal(q[1:], [1.0, 2.0])
    np.testing.assert_array_equal(qd[1:], [0.1, 0.2])


def test_joint_state_without_velocity(make: MakeMsg) -> None:
    names = cv.contract_joint_names(1)
    msg = cv.fill_joint_state(make("sensor_msgs/msg/JointState"), names, [0.01, 1.0, 2.0])
    assert cv.joint_state_to_arrays(msg)[2] is None
    q, qd = cv.joint_state_to_q(msg, names)
    np.testing.assert_array_equal(q, [0.01, 1.0, 2.0])
    assert np.isnan(qd).all()


def test_joint_state_skip_nan(make: MakeMsg) -> None:
    names = cv.contract_joint_names(1)
    msg = cv.fill_joint_state(
        make("sensor_msgs/msg/JointState"), names, [math.nan, 1.0, 2.0], [0.0, 0.1, 0.2], skip_nan=True
    )
    assert list(msg.name) == names[1:]
    np.testing.assert_array_equal(np.asarray(msg.velocity), [0.1, 0.2])


def test_joint_state_errors(make: MakeMsg) -> None:
    msg = make("sensor_msgs/msg/JointState")
    with pytest.raises(ValueError, match="2 values for 3 names"):
        cv.fill_joint_state(msg, ["a", "b", "c"], [1.0, 2.0])
    with pytest.raises(ValueError, match="velocity"):
        cv.fill_joint_state(msg, ["a", "b"], [1.0, 2.0], [1.0])
    msg.name = ["a", "b"]
    msg.position = np.array([1.0])
    with pytest.raises(ValueError, match="position"):
        cv.joint_state_to_arrays(msg)
    msg.name = ["a", "a"]
    msg.position = np.array([1.0, 2.0])
    with pytest.raises(ValueError, match="twice"):
        cv.joint_state_to_q(msg, ["a"])


# --- FluidPressure and commands ---------------------------------------------------------------------
def test_fluid_pressure_round_trip(make: MakeMsg) -> None:
    msg = cv.fill_fluid_pressure(
        make("sensor_msgs/msg/FluidPressure"), -2.5e4, 4.0, t_ns=11, frame_id=cv.bellow_frame(1)
    )
    assert cv.fluid_pressure_to_array(msg) == (-2.5e4, 4.0)
    assert msg.header.frame_id == "bellow1" and cv.header_stamp_ns(msg) == 11


def test_pressure_command_valid(make: MakeMsg) -> None:
    msg = cv.fill_pressure_command(make("std_msgs/msg/Float64MultiArray"), [1e4, 0.0, -5e3])
    arr = cv.pressure_command_to_array(msg, 3)
    np.testing.assert_array_equal(arr, [1e4, 0.0, -5e3])
    assert arr.dtype == np.float64
    np.testing.assert_array_equal(cv.pressure_command_to_array([1, 2]), [1.0, 2.0])
    np.testing.assert_array_equal(cv.pressure_command_to_array(np.array([1, 2]), 2), [1.0, 2.0])
    np.testing.assert_array_equal(cv.pressure_command_to_array(np.array([[1.0], [2.0]])), [1.0, 2.0])


@pytest.mark.parametrize(
    ("values", "n", "match"),
    [
        ([], 3, "empty"),
        ([1.0, 2.0], 3, "got 2 values, expected 3"),
        ([1.0, math.nan, 2.0], 3, "bellow 2"),
        ([math.inf, 1.0, 2.0], 3, "bellow 1"),
        (["a", "b"], None, "expected numbers"),
    ],
)
def test_pressure_command_rejected(make: MakeMsg, values: list[Any], n: int | None, match: str) -> None:
    msg = make("std_msgs/msg/Float64MultiArray")
    if all(isinstance(v, float) for v in values):
        msg.data = np.array(values, dtype=np.float64)
        source: Any = msg
    else:
        source = values
    with pytest.raises(cv.CommandError, match=match) as info:
        cv.pressure_command_to_array(source, n)
    assert isinstance(info.value, ValueError)
    assert "\n" not in str(info.value)


def test_fill_pressure_command_rejects_nan(make: MakeMsg) -> None:
    with pytest.raises(cv.CommandError):
        cv.fill_pressure_command(make("std_msgs/msg/Float64MultiArray"), [0.0, math.nan])


# --- geometry ---------------------------------------------------------------------------------------
def test_point_stamped_round_trip(make: MakeMsg) -> None:
    msg = cv.fill_point_stamped(make("geometry_msgs/msg/PointStamped"), [0.01, -0.02, 0.06], t_ns=9)
    np.testing.assert_array_equal(cv.point_stamped_to_array(msg), [0.01, -0.02, 0.06])
    assert msg.header.frame_id == "soft_base"
    with pytest.raises(ValueError, match="expected 3"):
        cv.fill_point_stamped(msg, [1.0, 2.0])


def _random_rotations(n: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        a, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        out.append(a * np.sign(np.linalg.det(a)))
    # near the branches of Shepperd's method: 180 deg turns about each axis
    out += [np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0]), np.eye(3)]
    return out


def test_quaternion_matrix_round_trip() -> None:
    for rot in _random_rotations(200):
        q = cv.matrix_to_quat_xyzw(rot)
        assert q[3] >= 0.0
        assert abs(np.linalg.norm(q) - 1.0) < 1e-12
        np.testing.assert_allclose(cv.quat_xyzw_to_matrix(q), rot, atol=1e-12)


def test_quaternion_known_values() -> None:
    s = math.sqrt(0.5)
    rz90 = cv.quat_xyzw_to_matrix([0.0, 0.0, s, s])
    np.testing.assert_allclose(rz90 @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(cv.quat_xyzw_to_matrix([0.0, 0.0, 0.0, 2.0]), np.eye(3))  # normalised
    with pytest.raises(ValueError):
        cv.quat_xyzw_to_matrix([0.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError):
        cv.matrix_to_quat_xyzw(np.eye(4))


def test_quaternion_and_vector_messages(make: MakeMsg) -> None:
    q = cv.fill_quaternion(make("geometry_msgs/msg/Quaternion"), [0.1, 0.2, 0.3, 0.9])
    np.testing.assert_array_equal(cv.quaternion_to_array(q), [0.1, 0.2, 0.3, 0.9])
    v = cv.fill_vector3(make("geometry_msgs/msg/Vector3"), [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(cv.vector3_to_array(v), [1.0, 2.0, 3.0])


# --- Imu --------------------------------------------------------------------------------------------
def test_imu_round_trip(make: MakeMsg) -> None:
    quat = cv.matrix_to_quat_xyzw(_random_rotations(1, seed=3)[0])
    acc_cov = np.arange(9.0).reshape(3, 3)
    msg = cv.fill_imu(
        make("sensor_msgs/msg/Imu"),
        quat,
        [0.1, -0.2, 0.3],
        [0.0, 0.0, 9.81],
        quat_cov=1e-4,
        gyro_cov=[1e-5, 2e-5, 3e-5],
        acc_cov=acc_cov,
        t_ns=123,
        frame_id="tip",
    )
    got = cv.imu_to_arrays(msg)
    np.testing.assert_allclose(got.quat_xyzw, quat)
    np.testing.assert_array_equal(got.gyro, [0.1, -0.2, 0.3])
    np.testing.assert_array_equal(got.acc, [0.0, 0.0, 9.81])
    np.testing.assert_array_equal(got.quat_cov, np.eye(3) * 1e-4)
    np.testing.assert_array_equal(got.gyro_cov, np.diag([1e-5, 2e-5, 3e-5]))
    np.testing.assert_array_equal(got.acc_cov, acc_cov)
    assert got.has_orientation and msg.header.frame_id == "tip" and cv.header_stamp_ns(msg) == 123


def test_imu_without_orientation(make: MakeMsg) -> None:
    msg = cv.fill_imu(make("sensor_msgs/msg/Imu"), None, [0.0] * 3, [0.0, 0.0, 9.81])
    got = cv.imu_to_arrays(msg)
    assert not got.has_orientation
    assert got.quat_cov[0, 0] == -1.0
    np.testing.assert_array_equal(got.quat_xyzw, [0.0, 0.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="shape"):
        cv.fill_imu(msg, None, [0.0] * 3, [0.0] * 3, gyro_cov=np.zeros(4))


def test_string(make: MakeMsg) -> None:
    msg = cv.fill_string(make("std_msgs/msg/String"), "robot: {}")
    assert cv.string_data(msg) == "robot: {}"


# --- interoperability and layering -------------------------------------------------------------------
def test_rclpy_serialized_message_reads_through_rosbags() -> None:
    """What an rclpy node (or a raw recorder) serializes, rosbags decodes, and conversions reads."""
    from rclpy.serialization import serialize_message

    names = cv.contract_joint_names(1)
    msg = cv.fill_joint_state(_rclpy_message("sensor_msgs/msg/JointState"), names, [0.1, 2.0, 3.0], t_ns=77)
    decoded = deserialize(serialize_message(msg), "sensor_msgs/msg/JointState")
    q, _ = cv.joint_state_to_q(decoded, names)
    np.testing.assert_array_equal(q, [0.1, 2.0, 3.0])
    assert cv.header_stamp_ns(decoded) == 77


def test_conversions_imports_no_ros() -> None:
    """Static: no rclpy / message-package import; dynamic: importing it loads neither."""
    path = Path(cv.__file__)
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        mods: list[str] = []
        if isinstance(node, ast.Import):
            mods = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            mods = [node.module]
        for mod in mods:
            top = mod.split(".")[0]
            assert top not in {"rclpy", "rosbags"} and not top.endswith("_msgs"), f"imports {mod}"
    code = (
        "import sys, soft_model.conversions; "
        "bad = [m for m in sys.modules if m.split('.')[0] == 'rclpy' or m.split('.')[0].endswith('_msgs')]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr
