"""soft_model.conversions for camera topics (Image, CameraInfo) on rosbags AND rclpy messages.

Like test_conversions.py, the same function must work on both kinds of message objects; this
test file may import rclpy and message packages, conversions.py itself does not.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from soft_model import conversions as cv
from soft_model.bags import deserialize, new_message

MakeMsg = Callable[[str], Any]


def _rclpy_message(msgtype: str) -> Any:
    pkg, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)()


@pytest.fixture(params=["rosbags", "rclpy"])
def make(request: pytest.FixtureRequest) -> MakeMsg:
    """Factory of empty messages of one kind: rosbags dataclasses or rclpy message objects."""
    if request.param == "rosbags":
        return lambda msgtype: new_message(msgtype)
    return _rclpy_message


RGB = (np.arange(4 * 6 * 3) % 251).astype(np.uint8).reshape(4, 6, 3)
DEPTH = (np.arange(24, dtype=np.uint16) * 1000 + 7).reshape(4, 6)
K = np.array([[306.0, 0.0, 211.5], [0.0, 306.0, 119.5], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize("image", [RGB, DEPTH], ids=["rgb8", "16UC1"])
def test_image_round_trip(make: MakeMsg, image: np.ndarray) -> None:
    msg = cv.fill_image(make("sensor_msgs/msg/Image"), image, t_ns=1_500_000_000, frame_id="cam")
    assert msg.encoding == ("rgb8" if image.ndim == 3 else "16UC1")
    assert (msg.width, msg.height, msg.step) == (6, 4, image.strides[0]) and msg.is_bigendian == 0
    assert cv.header_stamp_ns(msg) == 1_500_000_000 and msg.header.frame_id == "cam"
    out = cv.image_to_array(msg)
    assert out.dtype == image.dtype and np.array_equal(out, image)


def test_image_encodings_padding_and_float_depth(make: MakeMsg) -> None:
    msg = make("sensor_msgs/msg/Image")
    msg.height, msg.width, msg.encoding, msg.is_bigendian = 4, 6, "bgr8", 0
    msg.step = 20  # 18 bytes of pixels + 2 bytes of row padding
    padded = np.zeros((4, 20), np.uint8)
    padded[:, :18] = RGB[:, :, ::-1].reshape(4, 18)
    msg.data = padded.reshape(-1).tobytes() if not hasattr(msg, "__msgtype__") else padded.reshape(-1)
    assert np.array_equal(cv.image_to_array(msg, cv.COLOR_ENCODINGS), RGB)  # bgr8 -> RGB
    m = np.full((4, 6), 0.25, np.float32)
    m[0, 0] = np.nan
    msg.encoding, msg.step = "32FC1", 24
    msg.data = m.tobytes() if not hasattr(msg, "__msgtype__") else np.frombuffer(m.tobytes(), np.uint8)
    d = cv.image_to_array(msg, cv.DEPTH_ENCODINGS)
    assert d.dtype == np.uint16 and d[0, 0] == 0 and np.all(d.reshape(-1)[1:] == 250)  # m -> mm
    big = DEPTH.astype(">u2")
    msg.encoding, msg.step, msg.is_bigendian = "16UC1", 12, 1
    msg.data = big.tobytes() if not hasattr(msg, "__msgtype__") else np.frombuffer(big.tobytes(), np.uint8)
    assert np.array_equal(cv.image_to_array(msg, cv.DEPTH_ENCODINGS), DEPTH)


def test_image_errors(make: MakeMsg) -> None:
    msg = cv.fill_image(make("sensor_msgs/msg/Image"), RGB)
    with pytest.raises(cv.ImageError, match="depth image: got encoding 'rgb8'"):
        cv.image_to_array(msg, cv.DEPTH_ENCODINGS, "depth image")
    msg.encoding = "mono8"
    with pytest.raises(cv.ImageError, match="encoding 'mono8'"):
        cv.image_to_array(msg)
    msg.encoding = "rgb8"
    msg.data = bytes(10) if not hasattr(msg, "__msgtype__") else np.zeros(10, np.uint8)
    with pytest.raises(cv.ImageError, match="bytes") as info:
        cv.image_to_array(msg)
    assert "\n" not in str(info.value) and isinstance(info.value, ValueError)
    msg.width = msg.height = 0
    with pytest.raises(cv.ImageError, match="empty"):
        cv.image_to_array(msg)
    with pytest.raises(cv.ImageError, match="expected"):
        cv.fill_image(make("sensor_msgs/msg/Image"), np.zeros((4, 6), np.uint8))


def test_camera_info_round_trip(make: MakeMsg) -> None:
    msg = cv.fill_camera_info(make("sensor_msgs/msg/CameraInfo"), 424, 240, K, t_ns=42, frame_id="cam")
    assert msg.distortion_model == "plumb_bob" and cv.header_stamp_ns(msg) == 42
    np.testing.assert_array_equal(np.asarray(msg.p).reshape(3, 4)[:, :3], K)
    w, h, k = cv.camera_info_to_k(msg)
    assert (w, h) == (424, 240)
    np.testing.assert_array_equal(k, K)
    msg.k = np.zeros(9)
    with pytest.raises(cv.ImageError, match="camera_info"):
        cv.camera_info_to_k(msg)


def test_rclpy_image_reads_through_rosbags() -> None:
    """An rclpy Image serialized by a node decodes with rosbags to the same array."""
    from rclpy.serialization import serialize_message

    msg = cv.fill_image(_rclpy_message("sensor_msgs/msg/Image"), RGB, t_ns=5)
    decoded = deserialize(serialize_message(msg), "sensor_msgs/msg/Image")
    assert np.array_equal(cv.image_to_array(decoded, cv.COLOR_ENCODINGS), RGB)
