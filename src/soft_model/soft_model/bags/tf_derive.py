"""TF for the bags: ``/tf`` and ``/tf_static`` derived from ``/joint_states`` + ``/robot_description``.

Used by ``soft-bag record --all`` when no node of the graph publishes ``/tf`` (e.g. no
``state_publisher``, or a graph without tf2_msgs): the recorder hands every recorded
``/joint_states`` and ``/robot_description`` message to :class:`TfDeriver`, which returns the
serialized ``tf2_msgs/msg/TFMessage`` messages to store (the same frames as the
``state_publisher`` node, :mod:`soft_model.core.frames`). Once a ``/tf`` publisher appears on DDS
the recorder records that instead and stops deriving (:meth:`TfDeriver.stop`), so a bag never
holds two sources of one frame.

Serialization is the rosbags Jazzy typestore's (:mod:`soft_model.bags.typestore`; no tf2_msgs
Python package needed).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from soft_model.core.frames import FrameTransform, link_frames, static_frames

TF_TYPE = "tf2_msgs/msg/TFMessage"
DESCRIPTION_TOPIC = "/robot_description"
JOINT_STATES_TOPIC = "/joint_states"


@dataclass(frozen=True)
class DerivedMessage:
    """One message to store: ``topic`` (``/tf`` or ``/tf_static``), CDR ``data``, log time ``t_ns`` [ns]."""

    topic: str
    data: bytes
    t_ns: int


class TfDeriver:
    """Turns recorded ``/robot_description`` and ``/joint_states`` (CDR bytes) into TF messages.

    Args:
        max_rate_hz: at most this many ``/tf`` messages per second of joint-state stamps.
        typestore: rosbags typestore (default: Jazzy's).
    """

    def __init__(self, max_rate_hz: float = 50.0, typestore: Any = None) -> None:
        from soft_model.bags.typestore import typestore as jazzy_typestore

        self.ts = typestore if typestore is not None else jazzy_typestore()
        self.period_ns = int(1e9 / max_rate_hz)
        self.body: Any = None
        self.names: list[str] = []
        self.q = np.zeros(0)
        self.last_ns = -(2**62)
        self.active = True
        self.errors = 0

    def stop(self) -> None:
        """A live ``/tf`` exists: derive nothing from now on."""
        self.active = False

    def feed(self, topic: str, data: bytes, t_ns: int) -> list[DerivedMessage]:
        """Offer one recorded message; returns the TF messages to store with it (often none)."""
        if not self.active or topic not in (DESCRIPTION_TOPIC, JOINT_STATES_TOPIC):
            return []
        import yaml
        from rosbags.serde import SerdeError

        try:
            if topic == DESCRIPTION_TOPIC:
                return self._description(data, t_ns)
            return self._joint_states(data, t_ns)
        except (SerdeError, ValueError, KeyError, IndexError, TypeError, yaml.YAMLError) as exc:  # malformed message: skip it, count it
            self.errors += 1
            if self.errors == 1:
                import sys

                print(f"soft-bag: cannot derive /tf from {topic}: {exc}", file=sys.stderr, flush=True)
            return []

    def _description(self, data: bytes, t_ns: int) -> list[DerivedMessage]:
        import yaml

        from soft_model.core.description import RobotDescription
        from soft_model.core.dynamics import Body

        tree = yaml.safe_load(self.ts.deserialize_cdr(data, "std_msgs/msg/String").data)
        if not isinstance(tree, dict):
            raise ValueError("/robot_description: not a YAML mapping")
        desc = RobotDescription.from_dict(tree.get("robot", tree))
        if self.body is not None and desc.joint_names() == self.names:
            return []
        self.body = Body.from_description(desc)
        self.names = desc.joint_names()
        self.q = np.zeros(len(self.names))
        return [DerivedMessage("/tf_static", self._serialize(static_frames(desc), t_ns), t_ns)]

    def _joint_states(self, data: bytes, t_ns: int) -> list[DerivedMessage]:
        if self.body is None:
            return []
        msg = self.ts.deserialize_cdr(data, "sensor_msgs/msg/JointState")
        stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec) or t_ns
        if 0 <= stamp - self.last_ns < self.period_ns:
            return []
        index = {n: i for i, n in enumerate(self.names)}
        for name, value in zip(msg.name, np.asarray(msg.position, float), strict=False):
            i = index.get(str(name))
            if i is not None and np.isfinite(value):
                self.q[i] = value
        self.last_ns = stamp
        return [DerivedMessage("/tf", self._serialize(link_frames(self.body, self.q), stamp), t_ns)]

    def _serialize(self, frames: tuple[FrameTransform, ...], stamp_ns: int) -> bytes:
        T = self.ts.types
        Time = T["builtin_interfaces/msg/Time"]
        Header = T["std_msgs/msg/Header"]
        sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
        out = []
        for f in frames:
            tr = T["geometry_msgs/msg/Vector3"](*(float(v) for v in f.translation))
            rot = T["geometry_msgs/msg/Quaternion"](*(float(v) for v in f.quat_xyzw))
            out.append(
                T["geometry_msgs/msg/TransformStamped"](
                    Header(Time(sec, nsec), f.parent), f.child, T["geometry_msgs/msg/Transform"](tr, rot)
                )
            )
        return bytes(self.ts.serialize_cdr(T[TF_TYPE](out), TF_TYPE))
