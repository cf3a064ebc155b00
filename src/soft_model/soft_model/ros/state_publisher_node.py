"""Node ``state_publisher``: the robot's TF tree from its configuration (the soft robot's
``robot_state_publisher``).

Subscribes ``joint_states`` (sensor_msgs/JointState, contract names) and ``robot_description``
(latched), both node-relative (:mod:`soft_model.ros.names`). Publishes on ``/tf``
``soft_base -> link1_tip -> ... -> link<N>_tip`` for every ``joint_states`` message (at most
``max_rate_hz``), stamped with the message's stamp, and once on ``/tf_static``
``link<N>_tip -> soft_tip`` (the IMU) and ``bellow<k>`` (frames of ``/bellow<k>/pressure``).
Frames and their maths: :mod:`soft_model.core.frames`.
Joints missing from a message keep their last value (0 at start).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import Any

import numpy as np
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from soft_model import conversions as cv
from soft_model.core.frames import link_frames, static_frames
from soft_model.ros.node_main import run_node
from soft_model.ros.params import declare_and_read, describe, param
from soft_model.ros.tf import TfPublisher

USAGE_HEAD = """usage: state_publisher [-h] [--ros-args -p NAME:=VALUE ... | --params-file FILE]

Publishes the soft robot's frames on /tf and /tf_static from joint_states and /robot_description
(see docs/ros_graph.md, "TF"). Parameters:
"""


@dataclass(frozen=True)
class StatePublisherParams:
    """Parameters of the ``state_publisher`` node (read once at start)."""

    max_rate_hz: float = param(
        50.0, "publish /tf for at most this many joint_states messages per second", unit="Hz",
        range=(0.1, 1000.0),
    )
    frame_prefix: str = param("", "prepended to every frame name (two robots in one graph: robot1/)")


class StatePublisherNode(Node):
    """joint_states + robot_description -> /tf, /tf_static."""

    def __init__(self) -> None:
        super().__init__("state_publisher")
        self.p = declare_and_read(self, StatePublisherParams)
        self.tf = TfPublisher(self, self.p.frame_prefix)
        self.body: Any = None
        self.names: list[str] = []
        self.q = np.zeros(0)
        self._last_ns = -(2**62)
        self._period_ns = int(1e9 / self.p.max_rate_hz)
        latched = QoSProfile(
            depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
        )
        self.create_subscription(String, "robot_description", self.on_description, latched)
        self.create_subscription(JointState, "joint_states", self.on_joint_states, 10)

    def on_description(self, msg: Any) -> None:
        """Build the kinematics of a new robot description; publish its static frames."""
        from soft_model.core.dynamics import Body
        from soft_model.tools.modelfile import description_from_yaml

        try:
            desc = description_from_yaml(cv.string_data(msg))
        except ValueError as exc:
            self.get_logger().error(f"robot_description: {exc}")
            return
        if self.body is not None and desc.joint_names() == self.names:
            return
        self.body = Body.from_description(desc)
        self.names = desc.joint_names()
        self.q = np.zeros(len(self.names))
        self.tf.publish_static(static_frames(desc), self.get_clock().now().nanoseconds)
        self.get_logger().info(f"robot {desc.name}: {desc.n_links} link(s), publishing /tf")

    def on_joint_states(self, msg: Any) -> None:
        """Publish the link frames at the message's configuration (throttled to ``max_rate_hz``)."""
        if self.body is None:
            return
        t_ns = cv.header_stamp_ns(msg) or self.get_clock().now().nanoseconds
        if t_ns - self._last_ns < self._period_ns and t_ns >= self._last_ns:
            return
        try:
            pos, _ = cv.joint_state_to_q(msg, self.names)
        except ValueError as exc:
            self.get_logger().warning(f"joint_states: {exc}", throttle_duration_sec=5.0)
            return
        ok = np.isfinite(pos)
        self.q[ok] = pos[ok]
        self._last_ns = t_ns
        self.tf.publish(link_frames(self.body, self.q), t_ns)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``state_publisher``; returns the exit status (2 on a bad parameter)."""
    return run_node(
        "state_publisher", StatePublisherNode, lambda: USAGE_HEAD + describe(StatePublisherParams), args
    )


if __name__ == "__main__":
    sys.exit(main())
