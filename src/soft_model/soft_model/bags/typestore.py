"""The ROS 2 Jazzy typestore of ``rosbags``: message definitions, CDR (de)serialization, zero messages.

One place for every tool: the recorder registers installed non-standard types here, the readers
decode with it, the writers serialize with it. No rclpy.
"""

from __future__ import annotations

import re
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from soft_model.bags.errors import BagError

__all__ = [
    "BELLOW_RE",
    "FLUID_PRESSURE",
    "LATCHED_QOS",
    "TOPIC_TYPES",
    "deserialize",
    "msgdef_and_hash",
    "new_message",
    "typestore",
]

TOPIC_TYPES: dict[str, str] = {
    "/pressure/command": "std_msgs/msg/Float64MultiArray",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/sim/joint_states": "sensor_msgs/msg/JointState",
    "/tip/position": "geometry_msgs/msg/PointStamped",
    "/imu/data": "sensor_msgs/msg/Imu",
    "/robot_description": "std_msgs/msg/String",
}
"""Contract topics (CONTRACT section 2) and their types; ``/bellow<k>/pressure`` is FluidPressure."""

FLUID_PRESSURE = "sensor_msgs/msg/FluidPressure"
BELLOW_RE = re.compile(r"^/bellow([1-9][0-9]*)/pressure$")

# rosbag2 writes "infinite" durations as (2^63 - 1) ns split into sec and nsec.
_INFINITE = QosTime(sec=9223372036, nsec=854775807)
LATCHED_QOS: Qos = Qos(
    history=QosHistory.KEEP_LAST,
    depth=1,
    reliability=QosReliability.RELIABLE,
    durability=QosDurability.TRANSIENT_LOCAL,
    deadline=_INFINITE,
    lifespan=_INFINITE,
    liveliness=QosLiveliness.AUTOMATIC,
    liveliness_lease_duration=_INFINITE,
    avoid_ros_namespace_conventions=False,
)
"""Offered QoS of latched topics (``/robot_description``): ``ros2 bag play`` then re-offers them latched."""


@lru_cache(maxsize=1)
def typestore() -> Typestore:
    """The ROS 2 Jazzy typestore of rosbags (type hashes identical to the Jazzy wheels')."""
    return get_typestore(Stores.ROS2_JAZZY)


def _installed_definition(msgtype: str) -> str | None:
    """Text of ``share/<pkg>/msg/<Name>.msg`` of an installed message package, or None."""
    pkg, _, name = msgtype.split("/")
    try:
        from ament_index_python.packages import get_package_share_directory

        return (Path(get_package_share_directory(pkg)) / "msg" / f"{name}.msg").read_text()
    except Exception:  # noqa: BLE001 - no ament index, no package or no file: not available
        return None


def msgdef_and_hash(msgtype: str, store: Typestore | None = None) -> tuple[str, str]:
    """(concatenated .msg definition, RIHS01 hash) of ``msgtype`` (``pkg/msg/Name``).

    A type the Jazzy typestore does not know is registered from its installed ``.msg`` file.

    Raises:
        BagError: the type is unknown and its definition cannot be found.
    """
    store = store or typestore()
    if msgtype not in store.fielddefs:
        text = _installed_definition(msgtype) if msgtype.count("/") == 2 else None
        if text is None:
            raise BagError(f"message type {msgtype}: definition not found (not a standard Jazzy type)")
        store.register(get_types_from_msg(text, msgtype))
    msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
    return msgdef, store.hash_rihs01(msgtype)


def deserialize(data: bytes, msgtype: str, store: Typestore | None = None) -> Any:
    """CDR bytes -> rosbags message, tolerating trailing bytes after the message.

    ``rclpy.serialization.serialize_message`` (Jazzy wheels) returns a buffer a few bytes longer than
    the message, which rosbags' strict ``deserialize_cdr`` rejects; bytes from a ``raw=True``
    subscription are exact. Both are accepted here.
    """
    store = store or typestore()
    try:
        return store.deserialize_cdr(data, msgtype)
    except SerdeError as exc:
        if "size mismatch" not in str(exc):
            raise
    msgdef = store.get_msgdef(msgtype)
    func = msgdef.deserialize_cdr_le if data[1] else msgdef.deserialize_cdr_be
    msg, _ = func(memoryview(data)[4:], 0, msgdef.cls, store)
    return msg


_NUMPY_BASE = {
    "bool": np.bool_,
    "byte": np.uint8,
    "char": np.uint8,
    "octet": np.uint8,
    "uint8": np.uint8,
    "int8": np.int8,
    "uint16": np.uint16,
    "int16": np.int16,
    "uint32": np.uint32,
    "int32": np.int32,
    "uint64": np.uint64,
    "int64": np.int64,
    "float32": np.float32,
    "float64": np.float64,
}


def _default_value(store: Typestore, desc: tuple[Any, Any]) -> Any:
    """Zero value of one field description of ``store.fielddefs`` (rosbags' Nodetype encoding)."""
    kind, rest = desc
    kind = int(kind)
    if kind == 1:  # BASE
        name = rest[0]
        if name in ("string", "wstring"):
            return ""
        if name == "bool":
            return False
        if name in ("float32", "float64"):
            return 0.0
        return 0
    if kind == 2:  # NAME (nested message)
        return new_message(rest, store)
    # ARRAY (3, fixed length) or SEQUENCE (4, length 0 by default)
    (sub_kind, sub_rest), length = rest
    count = int(length) if kind == 3 else 0
    if int(sub_kind) == 1 and sub_rest[0] in _NUMPY_BASE:
        return np.zeros(count, dtype=_NUMPY_BASE[sub_rest[0]])
    return [_default_value(store, (sub_kind, sub_rest)) for _ in range(count)]


def new_message(msgtype: str, store: Typestore | None = None) -> Any:
    """A rosbags message of ``msgtype`` (e.g. ``"sensor_msgs/msg/JointState"``) with zero/empty fields.

    Fill it with the ``soft_model.conversions.fill_*`` functions. Quaternions start at (0, 0, 0, 0).
    """
    store = store or typestore()
    if msgtype not in store.fielddefs:
        raise ValueError(f"msgtype: got {msgtype!r}, expected a type of the ROS 2 Jazzy typestore")
    _, fields = store.fielddefs[msgtype]
    cls = store.types[msgtype]
    return cls(**{name: _default_value(store, desc) for name, desc in fields})
