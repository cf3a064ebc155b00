"""TF frames of the robot (core.frames) and the recorder's derived TF (bags.tf_derive)."""

from __future__ import annotations

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from soft_model.bags.tf_derive import TfDeriver
from soft_model.core.description import LinkDescription, RobotDescription
from soft_model.core.dynamics import Body
from soft_model.core.frames import FrameTransform, link_frames, static_frames
from soft_model.core.kinematics import closed_form_tip
from soft_model.tools.modelfile import description_to_yaml

TS = get_typestore(Stores.ROS2_JAZZY)


def _two_link() -> RobotDescription:
    links = (
        LinkDescription(length=0.05, mass=0.02, radius=0.02, bellows=3, bellow_radius=0.012),
        LinkDescription(length=0.04, mass=0.02, radius=0.015, bellows=4, bellow_radius=0.01),
    )
    return RobotDescription(name="two", gravity=(0.0, 0.0, 9.81), links=links)


def test_each_link_frame_is_the_closed_form_arc_of_that_link() -> None:
    """A link is a constant-curvature arc in the frame of the link before (seed eq. 3.18): its tip
    frame relative to that frame is the one-link closed form, whatever the other links do."""
    desc = _two_link()
    q = np.array([0.1, 8.0, -3.0, -0.05, -4.0, 12.0])
    f1, f2 = link_frames(Body.from_description(desc), q)
    assert (f1.parent, f1.child, f2.parent, f2.child) == ("soft_base", "link1_tip", "link1_tip", "link2_tip")
    np.testing.assert_allclose(f1.translation, closed_form_tip(0.1, 8.0, -3.0, 0.05), atol=1e-12)
    np.testing.assert_allclose(f2.translation, closed_form_tip(-0.05, -4.0, 12.0, 0.04), atol=1e-12)


def test_planar_bend_turns_the_tip_axis_by_kappa_l() -> None:
    """kappa_x > 0 bends towards +x (CONTRACT section 1): the tip's z axis is (sin kL, 0, cos kL)."""
    desc = _two_link()
    q = np.array([0.0, 10.0, 0.0, 0.0, 0.0, 0.0])
    f1, _ = link_frames(Body.from_description(desc), q)
    z = f1.matrix()[:3, 2]
    np.testing.assert_allclose(z, [np.sin(0.5), 0.0, np.cos(0.5)], atol=1e-12)


def test_static_frames_put_the_bellows_where_the_contract_says() -> None:
    frames = {f.child: f for f in static_frames(_two_link())}
    assert frames["soft_tip"].parent == "link2_tip"
    np.testing.assert_allclose(frames["soft_tip"].matrix(), np.eye(4))
    # bellow 1 on +x of link 1; bellow 2 of 3 at azimuth -120 deg (y < 0); link 2's bellows 4..7
    np.testing.assert_allclose(frames["bellow1"].translation, [0.012, 0.0, 0.0], atol=1e-15)
    b2 = frames["bellow2"].translation
    assert b2[1] < 0 and np.isclose(np.arctan2(b2[1], b2[0]), -2 * np.pi / 3)
    assert [frames[f"bellow{k}"].parent for k in (3, 4, 7)] == ["soft_base", "link1_tip", "link1_tip"]
    np.testing.assert_allclose(frames["bellow5"].translation, [0.0, -0.01, 0.0], atol=1e-15)
    assert "bellow8" not in frames


def test_frame_transform_rejects_a_non_unit_quaternion() -> None:
    with pytest.raises(ValueError, match="quat_xyzw of x"):
        FrameTransform("a", "x", np.zeros(3), np.array([0.0, 0.0, 0.0, 2.0]))


def _joint_states(names: list[str], q: np.ndarray, t_ns: int) -> bytes:
    T = TS.types
    sec, ns = divmod(t_ns, 10**9)
    header = T["std_msgs/msg/Header"](T["builtin_interfaces/msg/Time"](sec, ns), "soft_base")
    msg = T["sensor_msgs/msg/JointState"](header, names, q, np.zeros(0), np.zeros(0))
    return bytes(TS.serialize_cdr(msg, "sensor_msgs/msg/JointState"))


def test_recorder_derives_tf_from_joint_states_and_description() -> None:
    desc = _two_link()
    text = TS.serialize_cdr(TS.types["std_msgs/msg/String"](description_to_yaml(desc)), "std_msgs/msg/String")
    d = TfDeriver(max_rate_hz=50.0)
    assert d.feed("/joint_states", _joint_states(desc.joint_names(), np.zeros(6), 1), 1) == []  # no robot yet
    (static,) = d.feed("/robot_description", bytes(text), 5)
    msg = TS.deserialize_cdr(static.data, "tf2_msgs/msg/TFMessage")
    children = [t.child_frame_id for t in msg.transforms]
    assert static.topic == "/tf_static" and children[0] == "soft_tip" and len(children) == 1 + 7
    q = np.array([0.1, 8.0, -3.0, -0.05, -4.0, 12.0])
    t0 = 10**18
    out = []
    for i in range(100):  # 1 s of joint states at 100 Hz -> /tf at 50 Hz
        out += d.feed("/joint_states", _joint_states(desc.joint_names(), q, t0 + i * 10_000_000), t0 + i)
    assert len(out) == 50 and all(m.topic == "/tf" for m in out)
    tf = TS.deserialize_cdr(out[-1].data, "tf2_msgs/msg/TFMessage")
    assert [t.child_frame_id for t in tf.transforms] == ["link1_tip", "link2_tip"]
    t2 = tf.transforms[1]
    assert t2.header.frame_id == "link1_tip" and t2.header.stamp.sec * 10**9 + t2.header.stamp.nanosec == (
        t0 + 98 * 10_000_000
    )
    p = t2.transform.translation
    np.testing.assert_allclose([p.x, p.y, p.z], closed_form_tip(-0.05, -4.0, 12.0, 0.04), atol=1e-12)
    assert d.feed("/joint_states", b"\x00\x01", 3) == [] and d.errors == 1  # malformed: skipped, counted
    d.stop()
    assert d.feed("/joint_states", _joint_states(desc.joint_names(), q, t0 + 2 * 10**9), 4) == []
