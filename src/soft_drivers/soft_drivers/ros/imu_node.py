"""Node ``imu``: MPU-6050 -> /imu/data_raw and /imu/data (sensor_msgs/Imu) at ``rate`` Hz.

States: ``init`` (WHO_AM_I, reset, configure; retried every tick until it works), ``bias``
(collects ``bias_samples`` gyro samples at rest, the robot must not move), ``run``. Bus errors
(OSError) are retried ``max_retries`` times within a tick; after ``reinit_after`` failed ticks
the device is re-initialised (it may have browned out). Nothing is fatal; everything is
reported on /diagnostics once per ``diagnostics_period``. Frame: ``frame_id`` (default
``soft_tip``), orientation of that frame in ``soft_base`` (docs/drivers.md).
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from sensor_msgs.msg import Imu

from soft_drivers.core.i2c import open_smbus
from soft_drivers.core.mpu6050 import ACCEL_RANGES_G, GYRO_RANGES_DPS, MPU6050, ImuPipeline, MPU6050Config
from soft_drivers.core.orientation import ComplementaryFilter, VqfFilter
from soft_drivers.ros.hil import load_plugin
from soft_model.conversions import fill_imu
from soft_model.ros.node_main import run_node, set_realtime
from soft_model.ros.params import ParameterError, declare_and_read, describe, param

USAGE_HEAD = """usage: imu [-h] [--ros-args -p NAME:=VALUE ... | --params-file FILE]

Reads an MPU-6050 (I2C, or an emulated one with backend:=fake) at `rate` Hz, estimates the
gyro bias at start (keep the robot still), runs an attitude filter (VQF, or our complementary
filter with filter:=complementary), and publishes
/imu/data_raw and /imu/data (sensor_msgs/Imu, frame `frame_id`). Bus errors are retried and
reported on /diagnostics. See docs/drivers.md and config/drivers/imu.yaml.

Parameters (read once at start, read-only):
"""


@dataclass(frozen=True)
class ImuParams:
    """Parameters of the ``imu`` node (the spec table, see soft_model.ros.params)."""

    backend: str = param("fake", "hardware backend", choices=("i2c", "fake"))
    i2c_bus: int = param(1, "I2C bus number (/dev/i2c-N)", range=(0, 255))
    address: int = param(0x68, "MPU-6050 7-bit address (104 = 0x68; 105 = 0x69 with AD0 high)",
                         range=(0x08, 0x77))
    rate: float = param(200.0, "sample/publish rate (SMPLRT_DIV follows)", unit="Hz", range=(4.0, 1000.0))
    rt_priority: int = param(
        0, "run the node's executor thread with SCHED_FIFO at this priority (0: normal)", range=(0, 99))
    accel_range_g: int = param(4, "accelerometer full scale", unit="g", choices=ACCEL_RANGES_G)
    gyro_range_dps: int = param(500, "gyro full scale", unit="deg/s", choices=GYRO_RANGES_DPS)
    dlpf_cfg: int = param(3, "DLPF_CFG (3: 44 Hz accel / 42 Hz gyro bandwidth)", range=(0, 6))
    bias_samples: int = param(100, "gyro samples averaged at start (robot at rest)", range=(0, 100000))
    gravity: tuple[float, ...] = param((0.0, 0.0, 9.81), "gravity vector in soft_base", unit="m/s^2")
    filter: str = param("vqf", "attitude filter: vqf (maintained VQF) or complementary (numpy only)",
                        choices=("vqf", "complementary"))
    filter_tau_acc: float = param(1.0, "vqf: accelerometer time constant (tauAcc)", unit="s",
                                  range=(0.01, 100.0))
    filter_kp: float = param(2.0, "complementary filter tilt gain", unit="1/s", range=(0.0, 1000.0))
    filter_ki: float = param(0.0, "complementary filter bias gain", unit="1/s^2", range=(0.0, 1000.0))
    frame_id: str = param("soft_tip", "frame_id of the IMU messages (the tip frame)")
    orientation_stddev_tilt: float = param(0.02, "roll/pitch standard deviation", unit="rad",
                                           range=(0.0, 10.0))
    orientation_stddev_yaw: float = param(0.2, "yaw standard deviation (gyro only)", unit="rad",
                                          range=(0.0, 10.0))
    max_retries: int = param(3, "immediate retries of a failed read per period", range=(0, 100))
    reinit_after: int = param(20, "failed periods before re-initialising the chip", range=(1, 100000))
    diagnostics_period: float = param(1.0, "period of /diagnostics", unit="s", range=(0.01, 3600.0))
    fake_error_rate: float = param(0.0, "emulated I2C error probability per transaction", range=(0.0, 1.0))
    fake_gyro_bias: tuple[float, ...] = param((0.0, 0.0, 0.0), "emulated gyro bias", unit="rad/s")
    fake_gyro_noise: float = param(0.002, "emulated gyro noise std", unit="rad/s", range=(0.0, 10.0))
    fake_accel_noise: float = param(0.02, "emulated accel noise std", unit="m/s^2", range=(0.0, 100.0))
    fake_orientation: tuple[float, ...] = param(
        (1.0, 0.0, 0.0, 0.0), "emulated orientation (w, x, y, z) of the tip in soft_base"
    )
    fake_seed: int = param(0, "seed of the emulation", range=(0, 2**31 - 1))
    fake_plugin: str = param("", "HIL hook module:callable, called as f(node, device) with the FakeMPU6050")


class ImuNode(Node):
    """MPU-6050 driver node; parameters are read once."""

    def __init__(self) -> None:
        super().__init__("imu")
        p = self.p = declare_and_read(self, ImuParams)  # ParameterError (ValueError): one line
        for name, size in (("gravity", 3), ("fake_gyro_bias", 3), ("fake_orientation", 4)):
            if len(getattr(p, name)) != size:
                raise ParameterError(f"parameter {name}: got {len(getattr(p, name))} values, expected {size}")
        backend, bus_no, address, self.rate = p.backend, p.i2c_bus, p.address, p.rate
        cfg = MPU6050Config(address=address, accel_range_g=p.accel_range_g, gyro_range_dps=p.gyro_range_dps,
                            dlpf_cfg=p.dlpf_cfg, sample_rate_hz=self.rate)
        bias_samples, gravity, kp, ki = p.bias_samples, p.gravity, p.filter_kp, p.filter_ki
        self.frame_id = p.frame_id
        max_retries, reinit_after, diag_period = p.max_retries, p.reinit_after, p.diagnostics_period
        tilt_sd, yaw_sd = p.orientation_stddev_tilt, p.orientation_stddev_yaw
        fake_rate, fake_bias, fake_gn, fake_an = (p.fake_error_rate, p.fake_gyro_bias, p.fake_gyro_noise,
                                                  p.fake_accel_noise)
        fake_q, fake_seed, plugin = p.fake_orientation, p.fake_seed, p.fake_plugin
        self.fake = None
        if backend == "fake":
            from soft_drivers.core.fake_devices import FakeMPU6050Bus

            bus = FakeMPU6050Bus(address=int(address), error_rate=fake_rate, seed=int(fake_seed),
                                 gravity=tuple(gravity), gyro_bias=tuple(fake_bias), gyro_noise=fake_gn,
                                 accel_noise=fake_an)
            bus.device.set_motion(q_wxyz=fake_q)
            self.fake = bus.device
            self.hardware_id = f"mpu6050@fake:0x{int(address):02x}"
            if plugin:
                load_plugin(plugin)(self, self.fake)
        else:
            bus = open_smbus(int(bus_no))
            self.hardware_id = f"mpu6050@i2c-{bus_no}:0x{int(address):02x}"
        self.bus = bus
        self.imu = MPU6050(bus, cfg)
        acc_var, gyr_var = cfg.noise_variances()
        self.accel_cov = np.full(3, acc_var)  # diagonal [(m/s^2)^2]
        self.gyro_cov = np.full(3, gyr_var)  # diagonal [(rad/s)^2]
        self.orient_cov = np.array([tilt_sd**2, tilt_sd**2, yaw_sd**2])  # diagonal [rad^2], about x y z
        attitude = (VqfFilter(gravity=gravity, sample_period=1.0 / self.rate, tau_acc=p.filter_tau_acc)
                    if p.filter == "vqf" else ComplementaryFilter(gravity=gravity, kp=kp, ki=ki))
        self.pipeline = ImuPipeline(self.imu, attitude,
                                    bias_samples=bias_samples, max_retries=max_retries,
                                    reinit_after=reinit_after)
        self._reported_state = "init"
        self.pub_raw = self.create_publisher(Imu, "imu/data_raw", 10)
        self.pub_data = self.create_publisher(Imu, "imu/data", 10)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.timer = self.create_timer(1.0 / self.rate, self.on_timer)
        self.diag_timer = self.create_timer(diag_period, self.publish_diagnostics)
        set_realtime(self.get_logger(), p.rt_priority)
        self.get_logger().info(f"{self.hardware_id} rate={self.rate} Hz accel ±{cfg.accel_range_g} g "
                               f"gyro ±{cfg.gyro_range_dps} deg/s dlpf={cfg.dlpf_cfg} frame={self.frame_id}")

    # -- callbacks ------------------------------------------------------------------------
    def on_timer(self) -> None:
        """One sample period: step the pipeline and publish what it delivers."""
        out = self.pipeline.step(time.monotonic())
        h = self.pipeline.health
        if h.state != self._reported_state:
            if h.state == "run":
                bias = np.round(self.imu.gyro_bias, 5).tolist()
                self.get_logger().info(f"running; gyro bias [rad/s]: {bias}")
            elif h.state == "init":
                self.get_logger().warning(f"re-initialising the MPU-6050 after bus errors: {h.last_error}")
            self._reported_state = h.state
        if out is None:
            if h.state == "init" and h.bus_errors:
                self.get_logger().warning(f"MPU-6050 not answering, retrying: {h.last_error}",
                                          throttle_duration_sec=2.0)
            return
        sample, q = out.sample, out.orientation  # q: (w, x, y, z)
        t_ns = self.get_clock().now().nanoseconds
        cov = {"gyro_cov": self.gyro_cov, "acc_cov": self.accel_cov, "t_ns": t_ns, "frame_id": self.frame_id}
        self.pub_raw.publish(fill_imu(Imu(), None, sample.gyro, sample.accel, **cov))
        quat_xyzw = (q[1], q[2], q[3], q[0])
        self.pub_data.publish(fill_imu(Imu(), quat_xyzw, sample.gyro, sample.accel, quat_cov=self.orient_cov,
                                       **cov))

    def publish_diagnostics(self) -> None:
        """Bus health on /diagnostics: ERROR while not delivering, WARN after retried errors, else OK."""
        h = self.pipeline.health
        st = DiagnosticStatus()
        st.name = f"{self.get_name()}: MPU-6050"
        st.hardware_id = self.hardware_id
        st.level = bytes([h.level()])
        if h.level() == 2:
            st.message = f"not delivering ({h.state}): {h.last_error}"
        elif h.level() == 1:
            st.message = f"{h.errors_in_period} bus errors (retried): {h.last_error}"
        else:
            st.message = "running" if h.state == "run" else h.state
        vals = {"state": h.state, "bus_errors": h.bus_errors, "errors_last_period": h.errors_in_period,
                "consecutive_failures": h.consecutive_failures, "reinitializations": h.reinitializations,
                "samples": h.samples, "gyro_bias_rad_s": np.round(self.imu.gyro_bias, 6).tolist(),
                "last_error": h.last_error}
        st.values = [KeyValue(key=k, value=str(v)) for k, v in vals.items()]
        h.new_period()
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = self.get_clock().now().to_msg()
        self.pub_diag.publish(arr)


def _close_bus(node: ImuNode) -> None:
    """Release the I2C bus (in ``finally`` of :func:`main`)."""
    try:
        node.bus.close()
    except OSError:
        pass


def main(args: list[str] | None = None) -> int:
    """Entry point of ``imu``; returns the exit status (2 bad parameter, 1 bus cannot be opened)."""
    return run_node("imu", ImuNode, lambda: USAGE_HEAD + describe(ImuParams), args, cleanup=_close_bus)


if __name__ == "__main__":
    sys.exit(main())
