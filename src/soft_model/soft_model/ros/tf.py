"""TF output of the nodes: :class:`~soft_model.core.frames.FrameTransform` -> ``tf2_msgs/TFMessage``.

``/tf`` (moving frames) and ``/tf_static`` (fixed frames, transient local, depth 1: every static
transform of a publisher goes in its one latched message, as tf2's StaticTransformBroadcaster does).
TF topics are absolute (``/tf``), as in ROS: a namespace does not move them; two robots in one graph
use ``frame_prefix`` (e.g. ``robot1/``) so that their frames do not collide.

``tf2_msgs`` has no wheel: ``make setup`` builds it (scripts/build_tf2_msgs.sh). Without it
:class:`TfPublisher` logs one warning and publishes nothing (the recorder still derives ``/tf``
for the bags, see :mod:`soft_model.bags.tf_derive`).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from soft_model import conversions as cv
from soft_model.core.frames import FrameTransform

TF_TOPIC = "/tf"
TF_STATIC_TOPIC = "/tf_static"


def fill_transform_stamped(msg: Any, f: FrameTransform, t_ns: int, prefix: str = "") -> Any:
    """Write ``f`` stamped ``t_ns`` [ns] into a ``geometry_msgs/TransformStamped``-like object."""
    cv.fill_header(msg.header, t_ns, prefix + f.parent)
    msg.child_frame_id = prefix + f.child
    tr = msg.transform.translation
    tr.x, tr.y, tr.z = (float(v) for v in f.translation)
    cv.fill_quaternion(msg.transform.rotation, f.quat_xyzw)
    return msg


class TfPublisher:
    """``/tf`` and ``/tf_static`` publishers of one node.

    Args:
        node: the rclpy node. frame_prefix: prepended to every frame name ("" for one robot).
    """

    def __init__(self, node: Any, frame_prefix: str = "") -> None:
        self.node = node
        self.prefix = frame_prefix
        self.static: dict[str, FrameTransform] = {}
        try:
            from tf2_msgs.msg import TFMessage
        except ImportError:
            node.get_logger().warning(
                "tf2_msgs is not installed (run `make setup`): no /tf or /tf_static from this node"
            )
            self.available = False
            return
        from geometry_msgs.msg import TransformStamped
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        self.available = True
        self._TF, self._TS = TFMessage, TransformStamped
        self.pub = node.create_publisher(TFMessage, TF_TOPIC, 10)
        latched = QoSProfile(
            depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
        )
        self.pub_static = node.create_publisher(TFMessage, TF_STATIC_TOPIC, latched)

    def _message(self, frames: Iterable[FrameTransform], t_ns: int) -> Any:
        return self._TF(transforms=[fill_transform_stamped(self._TS(), f, t_ns, self.prefix) for f in frames])

    def publish(self, frames: Iterable[FrameTransform], t_ns: int) -> None:
        """Publish moving frames on ``/tf`` stamped ``t_ns`` [ns]."""
        if self.available:
            self.pub.publish(self._message(frames, t_ns))

    def publish_static(self, frames: Iterable[FrameTransform], t_ns: int) -> None:
        """Add (or replace, by child frame) fixed frames and republish all of them on ``/tf_static``."""
        for f in frames:
            self.static[f.child] = f
        if self.available:
            self.pub_static.publish(self._message(self.static.values(), t_ns))
