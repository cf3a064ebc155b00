"""Topic names of the nodes: the contract's names (CONTRACT section 2), node-relative.

Every node of the stack subscribes and publishes ``joint_states``, ``bellow<k>/pressure``,
``pressure/command``, ``imu/data``, ``robot_description``, ... without the leading slash, so that
in the root namespace they are the contract's names (``/joint_states``) and a namespace
(``--ros-args -r __ns:=/robot1``) moves a whole robot (``/robot1/joint_states``). Absolute on
purpose: ``/tf``, ``/tf_static``, ``/clock`` and ``/diagnostics`` (one per graph, as in ROS).
"""

from __future__ import annotations

from soft_model import conversions as cv


def relative(topic: str) -> str:
    """The node-relative form of a contract topic: ``/joint_states`` -> ``joint_states``."""
    return topic.lstrip("/")


def bellow_pressure(k: int) -> str:
    """Node-relative topic of bellow ``k`` (1-based): ``bellow<k>/pressure``."""
    return relative(cv.bellow_topic(k))
