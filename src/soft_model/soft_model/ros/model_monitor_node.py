"""Node ``model_monitor``: run the model beside the robot and publish how far it is off, live.

The model (``model_file``) is integrated at ``rate_hz`` by the same implicit trapezoid as the
plant, driven by the latest measured ``/bellow<k>/pressure`` (held between messages). It starts
from the first ``/joint_states`` (joints missing there start at 0, velocities at 0 when the
message has none) and is re-anchored to the latest ``/joint_states`` every ``reanchor_interval``
seconds (0: only at start), so the error shows how the model drifts over one interval.

Publishes (at ``rate_hz``, stamped with the node clock):

- ``/model/joint_states`` (sensor_msgs/JointState): the model's prediction of the measurement,
  ``position`` = ``output(model, q)`` (measurement effects applied), ``velocity`` = qd [contract units];
- ``/model/error`` (sensor_msgs/JointState): ``position`` = prediction - latest measurement per
  joint (the latest value of each joint seen on ``/joint_states``; joints never measured are left
  out), ``velocity`` empty;
- ``/model/nrmse`` (std_msgs/Float64): over the last ``error_window`` seconds, the mean over the
  measured joints of RMS(error) / std(measurement) (CONTRACT section 6's nrmse, computed live;
  NaN until the window holds two samples of a joint with non-zero spread).
"""

from __future__ import annotations

import collections
import sys
from dataclasses import dataclass
from typing import Any

import numpy as np

from soft_model.ros import names
from soft_model.ros.node_main import MODEL_ERRORS, run_node
from soft_model.ros.params import (
    declare_and_read,
    describe,
    load_node_model,
    param,
)

USAGE_HEAD = """usage: model_monitor [-h] [--ros-args -p NAME:=VALUE ... | --params-file FILE]

Runs the model alongside the robot (see docs/ros_graph.md). Parameters:
"""


@dataclass(frozen=True)
class MonitorParams:
    """Parameters of the ``model_monitor`` node (read once at start)."""

    model_file: str = param("", "model file (robot description + effects) to run")
    rate_hz: float = param(100.0, "integration and publish rate", unit="Hz", range=(1.0, 5000.0))
    substeps: int = param(2, "trapezoid steps per publish period", range=(1, 100))
    reanchor_interval: float = param(
        5.0,
        "reset the model to the latest /joint_states this often (0: only at start)",
        unit="s",
        range=(0.0, 3600.0),
    )
    error_window: float = param(10.0, "window of the running nrmse", unit="s", range=(0.1, 3600.0))
    joint_states_topic: str = param("joint_states", "measured/estimated configuration to compare with")
    spatial_steps: int = param(30, "spatial steps of the body's sweep (SpatialSettings.n_s)", range=(1, 2000))


class ErrorWindow:
    """Running nrmse over a time window: mean over joints of RMS(pred - meas) / std(meas).

    Args:
        nq: joints. window: length [s].
    """

    def __init__(self, nq: int, window: float) -> None:
        self.nq, self.window = nq, window
        self.samples: collections.deque[tuple[float, np.ndarray, np.ndarray]] = collections.deque()

    def add(self, t: float, pred: np.ndarray, meas: np.ndarray) -> None:
        """Add a sample at t [s]; meas has NaN for joints not measured."""
        self.samples.append((t, pred.copy(), meas.copy()))
        while self.samples and self.samples[0][0] < t - self.window:
            self.samples.popleft()

    def nrmse(self) -> float:
        """The running nrmse (NaN if no joint has two samples with spread)."""
        if len(self.samples) < 2:
            return float("nan")
        P = np.array([s[1] for s in self.samples])
        Y = np.array([s[2] for s in self.samples])
        vals = []
        for j in range(self.nq):
            ok = np.isfinite(Y[:, j])
            if ok.sum() < 2:
                continue
            sd = float(np.std(Y[ok, j]))
            if sd <= 1e-12:
                continue
            vals.append(float(np.sqrt(np.mean((P[ok, j] - Y[ok, j]) ** 2))) / sd)
        return float(np.mean(vals)) if vals else float("nan")


def _make_node_class() -> type:
    """The Node subclass (lazily, so ``--help`` needs no rclpy)."""
    from rclpy.node import Node
    from sensor_msgs.msg import FluidPressure, JointState
    from std_msgs.msg import Float64

    from soft_model import conversions as cv
    from soft_model.core.integrate import TrapezoidStepper
    from soft_model.core.model import output as model_output
    from soft_model.ros.plant_node import plant_stepper

    class ModelMonitorNode(Node):
        """See the module docstring."""

        def __init__(self) -> None:
            super().__init__("model_monitor")
            p = declare_and_read(self, MonitorParams)
            self.p = p
            self.model = load_node_model(p.model_file, p.spatial_steps)
            self.desc = self.model.description
            self.names = self.desc.joint_names()
            self.nq, self.nb = self.model.nq, self.model.n_bellows
            self.u = np.zeros(self.nb)
            self.meas_q: np.ndarray | None = None
            self.meas_qd: np.ndarray | None = None
            self.stepper: TrapezoidStepper | None = None
            self.last_anchor = 0.0
            self.window = ErrorWindow(self.nq, p.error_window)
            self.anchors = 0
            self.divergences = 0
            self._output = model_output
            self._cv = cv
            self._JointState, self._Float64 = JointState, Float64
            for k in range(self.nb):
                self.create_subscription(
                    FluidPressure, names.bellow_pressure(k + 1), lambda m, k=k: self._on_pressure(k, m), 10
                )
            self.create_subscription(JointState, p.joint_states_topic, self._on_joint_states, 10)
            self.pub_model = self.create_publisher(JointState, "model/joint_states", 10)
            self.pub_error = self.create_publisher(JointState, "model/error", 10)
            self.pub_nrmse = self.create_publisher(Float64, "model/nrmse", 10)
            self.create_timer(1.0 / p.rate_hz, self._on_timer)
            self.get_logger().info(
                f"model {p.model_file} ({', '.join(self.model.names)}), {p.rate_hz:g} Hz, "
                f"re-anchored every {p.reanchor_interval:g} s to {p.joint_states_topic}"
            )

        def _on_pressure(self, k: int, msg: Any) -> None:
            self.u[k] = self._cv.fluid_pressure_to_array(msg)[0]

        def _on_joint_states(self, msg: Any) -> None:
            q, qd = self._cv.joint_state_to_q(msg, self.names)
            if self.meas_q is None:
                self.meas_q, self.meas_qd = q, qd
                return
            # a message may carry a subset of the joints: keep the latest value of each joint
            have = np.isfinite(q)
            self.meas_q[have] = q[have]
            self.meas_qd[have] = qd[have]

        def _anchor(self, t: float) -> None:
            q = np.nan_to_num(self.meas_q, nan=0.0)
            qd = None if self.meas_qd is None else np.nan_to_num(self.meas_qd, nan=0.0)
            x = self.model.initial_state(q, qd, self.u)
            h = 1.0 / (self.p.rate_hz * self.p.substeps)
            if self.stepper is None:
                self.stepper = plant_stepper(self.model, h)
                self.stepper.reset(0.0, x, self.u)
            else:
                self.stepper.reset(self.stepper.t, x, self.u)
            self.last_anchor = t
            self.anchors += 1

        def _on_timer(self) -> None:
            if self.meas_q is None:
                return
            t = self.get_clock().now().nanoseconds * 1e-9  # node clock: sim time under use_sim_time
            if self.stepper is None or (
                self.p.reanchor_interval > 0 and t - self.last_anchor >= self.p.reanchor_interval
            ):
                self._anchor(t)
            assert self.stepper is not None
            try:
                for _ in range(self.p.substeps):
                    self.stepper.step(self.u)
            except FloatingPointError as exc:
                # the model diverged on the measured inputs: that is a finding, not a reason to stop
                # the graph; start again from the latest measurement
                self.divergences += 1
                self.get_logger().warning(f"{exc}; re-anchored to the measurement", throttle_duration_sec=5.0)
                self._anchor(t)
            x = self.stepper.x
            q, qd = x[: self.nq], x[self.nq : 2 * self.nq]
            y = np.asarray(self._output(self.model, q), float)
            t_ns = self.get_clock().now().nanoseconds
            cv, JointState = self._cv, self._JointState
            self.pub_model.publish(
                cv.fill_joint_state(JointState(), self.names, y, qd, t_ns=t_ns, frame_id="soft_base")
            )
            err = y - self.meas_q
            self.pub_error.publish(
                cv.fill_joint_state(
                    JointState(), self.names, err, None, t_ns=t_ns, frame_id="soft_base", skip_nan=True
                )
            )
            self.window.add(t, y, self.meas_q)
            self.pub_nrmse.publish(self._Float64(data=self.window.nrmse()))

    return ModelMonitorNode


def main(args: list[str] | None = None) -> int:
    """Entry point of ``model_monitor``; returns the exit status (2 on bad parameters or model file)."""
    return run_node("model_monitor", lambda: _make_node_class()(),
                    lambda: USAGE_HEAD + describe(MonitorParams), args,
                    errors=(MODEL_ERRORS,))


if __name__ == "__main__":
    sys.exit(main())
