"""Node ``pressure_regulators``: /pressure/command -> regulators -> /bellow<k>/pressure.

Thin wrapper around :mod:`soft_drivers.core.safety` and :mod:`soft_drivers.core.regulators`
(parameters, safety behaviour and topics: docs/drivers.md). The set-points actually written to
the hardware are published on ``~/setpoint`` (std_msgs/Float64MultiArray [Pa]) whenever they
change and at least at 10 Hz.
"""

from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from sensor_msgs.msg import FluidPressure
from std_msgs.msg import Float64MultiArray

from soft_drivers.core.calibration import RegulatorCalibration
from soft_drivers.core.regulators import BACKENDS, make_backend
from soft_drivers.core.safety import CommandGuard, SafetyLimits
from soft_drivers.ros.hil import load_plugin
from soft_model.conversions import (
    CommandError,
    bellow_frame,
    fill_fluid_pressure,
    pressure_command_to_array,
)
from soft_model.ros.names import bellow_pressure
from soft_model.ros.node_main import run_node, set_realtime
from soft_model.ros.params import declare_and_read, describe, param, resolve_file

USAGE_HEAD = """usage: pressure_regulators [-h] [--ros-args -p NAME:=VALUE ... | --params-file FILE]

Drives proportional pressure regulators (MCP4728 + ADS1115 over I2C, a serial bridge, or
emulated devices) from /pressure/command (std_msgs/Float64MultiArray, Pa) and publishes
/bellow<k>/pressure (sensor_msgs/FluidPressure, Pa) at `rate` Hz.

Safety: values outside [pressure_min, pressure_max] are clamped (throttled warning); NaN/inf or
a wrong-length command is rejected (error) and the last valid command kept; no valid command
for `command_timeout` s vents every channel to 0 Pa; shutdown vents.
See docs/drivers.md and config/drivers/pressure_regulators.yaml.

Parameters (read once at start, read-only):
"""


@dataclass(frozen=True)
class RegulatorParams:
    """Parameters of the ``pressure_regulators`` node (the spec table, see soft_model.ros.params)."""

    backend: str = param("fake", "hardware backend", choices=BACKENDS)
    n_channels: int = param(3, "number of regulators = bellows, in bellow order", range=(1, 32))
    rate: float = param(125.0, "read/publish rate (>= 100 for the contract)", unit="Hz", range=(1.0, 1000.0))
    rt_priority: int = param(
        0, "run the node's executor thread with SCHED_FIFO at this priority (0: normal)", range=(0, 99))
    command_timeout: float = param(
        0.2, "watchdog: no valid command for this long vents to 0 Pa", unit="s", range=(0.01, 60.0)
    )
    pressure_min: float = param(-100_000.0, "lowest allowed set-point (gauge)", unit="Pa")
    pressure_max: float = param(100_000.0, "highest allowed set-point (gauge)", unit="Pa")
    pressure_variance: float = param(
        250_000.0, "variance written into FluidPressure.variance", unit="Pa^2", range=(0.0, 1e12)
    )
    calibration_file: str = param(
        "", "regulators.yaml with the volts<->Pa calibration (relative: working directory, then "
        "share/soft_model/); empty = built-in defaults"
    )
    i2c_bus: int = param(1, "I2C bus number (/dev/i2c-N)", range=(0, 255))
    dac_addresses: tuple[int, ...] = param(
        (0x60,), "MCP4728 7-bit addresses, 4 channels each", range=(0x08, 0x77)
    )
    adc_addresses: tuple[int, ...] = param(
        (0x48,), "ADS1115 7-bit addresses, 4 channels each", range=(0x08, 0x77)
    )
    adc_fsr_v: float = param(
        4.096, "ADS1115 PGA full scale", unit="V", choices=(6.144, 4.096, 2.048, 1.024, 0.512, 0.256)
    )
    adc_data_rate: int = param(
        860, "ADS1115 data rate", unit="samples/s", choices=(8, 16, 32, 64, 128, 250, 475, 860)
    )
    adc_mode: str = param("single_shot", "ADS1115 conversion mode", choices=("single_shot", "continuous"))
    serial_port: str = param("/dev/ttyACM0", "serial bridge device")
    serial_baud: int = param(115200, "serial bridge baud rate", unit="Bd", range=(300, 10_000_000))
    serial_timeout: float = param(0.05, "serial reply timeout", unit="s", range=(0.001, 10.0))
    serial_checksum: bool = param(False, "append/verify *HH line checksums")
    fake_transport: str = param("i2c", "emulated link of backend fake", choices=("i2c", "serial"))
    fake_time_constant: float = param(
        0.05, "emulated regulator time constant (0: instantaneous)", unit="s", range=(0.0, 10.0)
    )
    fake_noise_pa: float = param(0.0, "emulated output noise std", unit="Pa", range=(0.0, 1e5))
    fake_error_rate: float = param(0.0, "emulated I2C error probability per transaction", range=(0.0, 1.0))
    fake_seed: int = param(0, "seed of the emulation's noise and errors", range=(0, 2**31 - 1))
    fake_state_file: str = param(
        "", "if set, the emulated regulators' set-points [Pa] are written to this JSON file whenever "
        "they change (tests)"
    )
    fake_plugin: str = param("", "HIL hook module:callable, called as f(node, board) with the emulated board")


# keys of RegulatorParams handed to make_backend()
_BACKEND_OPTIONS = (
    "i2c_bus", "dac_addresses", "adc_addresses", "adc_fsr_v", "adc_data_rate", "adc_mode", "serial_port",
    "serial_baud", "serial_timeout", "serial_checksum", "fake_transport", "fake_time_constant",
    "fake_noise_pa", "fake_error_rate", "fake_seed",
)


def load_calibration_file(path: str, n_channels: int) -> RegulatorCalibration:
    """regulators.yaml -> calibration of ``n_channels`` channels (defaults when ``path`` is empty)."""
    if not path:
        return RegulatorCalibration.default(n_channels)
    try:
        doc = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"cannot read calibration file {path}: {exc}") from exc
    if not isinstance(doc, dict):
        raise ValueError(f"calibration file {path} is not a YAML mapping")
    return RegulatorCalibration.from_mapping(doc, n_channels)


class _StateFileWriter:
    """Listener of the emulated regulators: writes {t, setpoints_pa} atomically to a JSON file."""

    def __init__(self, path: str) -> None:
        self.path = Path(path)

    def __call__(self, t: float, setpoints_pa: np.ndarray) -> None:
        tmp = self.path.with_name(self.path.name + ".tmp")
        tmp.write_text(json.dumps({"t": t, "setpoints_pa": [float(x) for x in setpoints_pa]}))
        os.replace(tmp, self.path)


class PressureRegulatorsNode(Node):
    """Regulator driver node; all parameters are read once at construction."""

    def __init__(self) -> None:
        super().__init__("pressure_regulators")
        p = self.p = declare_and_read(self, RegulatorParams)  # ParameterError (ValueError): one line
        backend, rate, timeout = p.backend, p.rate, p.command_timeout
        p_min, p_max = p.pressure_min, p.pressure_max
        self.variance = p.pressure_variance
        cal_file = resolve_file(p.calibration_file) if p.calibration_file else ""
        opts = {k: getattr(p, k) for k in _BACKEND_OPTIONS}
        state_file, plugin = p.fake_state_file, p.fake_plugin
        self.n = p.n_channels
        self.guard = CommandGuard(self.n, SafetyLimits(p_min=p_min, p_max=p_max, command_timeout=timeout))
        calibration = load_calibration_file(cal_file, self.n)
        self.backend, self.fake = make_backend(backend, calibration, opts)
        if backend == "i2c":
            addrs = "+".join(f"0x{a:02x}" for a in [*opts["dac_addresses"], *opts["adc_addresses"]])
            self.hardware_id = f"i2c-{opts['i2c_bus']}:{addrs}"
        elif backend == "serial":
            self.hardware_id = f"serial:{opts['serial_port']}"
        else:
            self.hardware_id = f"fake:{opts['fake_transport']}"
        if state_file and self.fake is not None:
            self.fake.regulators.add_listener(_StateFileWriter(state_file))
        self.bus_errors = 0
        self.bus_errors_in_period = 0
        self.last_bus_error = ""
        self._closed = False
        self._last_published: np.ndarray | None = None
        self._ticks = 0
        self._setpoint_every = max(1, int(round(rate / 10.0)))
        try:
            self._write(np.zeros(self.n))  # configure and start vented
            if plugin:
                if self.fake is None:
                    raise ValueError("fake_plugin needs backend fake")
                load_plugin(plugin)(self, self.fake)
            self.pub_pressure = [
                self.create_publisher(FluidPressure, bellow_pressure(k + 1), 10) for k in range(self.n)
            ]
            self.pub_setpoint = self.create_publisher(Float64MultiArray, "~/setpoint", 10)
            self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
            self.sub = self.create_subscription(Float64MultiArray, "pressure/command", self.on_command, 10)
            self.timer = self.create_timer(1.0 / rate, self.on_timer)
            self.diag_timer = self.create_timer(1.0, self.publish_diagnostics)
            set_realtime(self.get_logger(), p.rt_priority)
        except Exception:
            self.vent_and_close()
            raise
        self.get_logger().info(
            f"backend={backend} ({self.hardware_id}) n_channels={self.n} rate={rate} Hz "
            f"command_timeout={timeout} s "
            f"limits=[{p_min}, {p_max}] Pa calibration={cal_file or 'built-in'}"
        )

    # -- helpers --------------------------------------------------------------------------
    def _write(self, setpoints: np.ndarray) -> bool:
        try:
            self.backend.write_setpoints(setpoints)
            return True
        except OSError as exc:
            self.bus_errors += 1
            self.bus_errors_in_period += 1
            self.last_bus_error = str(exc)
            self.get_logger().error(f"writing set-points failed: {exc}", throttle_duration_sec=1.0)
            return False

    def _publish_setpoint(self, setpoints: np.ndarray) -> None:
        """~/setpoint: on every change and at least at 10 Hz."""
        self.pub_setpoint.publish(Float64MultiArray(data=[float(x) for x in setpoints]))
        self._last_published = setpoints.copy()
        self._ticks = 0

    # -- callbacks ------------------------------------------------------------------------
    def on_command(self, msg: Float64MultiArray) -> None:
        """Validate/limit the command and write it at once (lower latency than the next tick)."""
        now = time.monotonic()
        try:
            values = pressure_command_to_array(msg, self.n)
        except CommandError as exc:
            res = self.guard.reject(str(exc))
        else:
            res = self.guard.submit(values, now)
        if not res.accepted:
            self.get_logger().error(f"rejected command: {res.error}; keeping the last valid set-points",
                                    throttle_duration_sec=1.0)
            return
        if res.clamped:
            self.get_logger().warning(
                f"command clamped to [{self.guard.limits.p_min}, {self.guard.limits.p_max}] Pa on channels "
                f"{list(res.clamped_channels)}", throttle_duration_sec=1.0)
        self._write(res.setpoints)

    def on_timer(self) -> None:
        """Watchdog, refresh the set-points, read and publish the pressures."""
        was_vented = self.guard.vented
        setpoints = self.guard.setpoints(time.monotonic())
        if self.guard.vented and not was_vented:
            self.get_logger().warning(
                f"no valid command for {self.guard.limits.command_timeout} s: venting all channels to 0 Pa")
        self._write(setpoints)
        self._ticks += 1
        if self._last_published is None or not np.array_equal(setpoints, self._last_published) \
                or self._ticks >= self._setpoint_every:
            self._publish_setpoint(setpoints)
        pressures = None
        for _ in range(2):  # one immediate retry: a single NACK should not drop a sample
            try:
                pressures = self.backend.read_pressures()
                break
            except OSError as exc:
                self.bus_errors += 1
                self.bus_errors_in_period += 1
                self.last_bus_error = str(exc)
        if pressures is None:
            self.get_logger().error(f"reading pressures failed: {self.last_bus_error}",
                                    throttle_duration_sec=1.0)
            return
        t_ns = self.get_clock().now().nanoseconds
        for k, pub in enumerate(self.pub_pressure):
            pub.publish(fill_fluid_pressure(FluidPressure(), float(pressures[k]), self.variance, t_ns=t_ns,
                                            frame_id=bellow_frame(k + 1)))

    def publish_diagnostics(self) -> None:
        """Counters and state on /diagnostics (1 Hz)."""
        c = self.guard.counters
        st = DiagnosticStatus()
        st.name = f"{self.get_name()}: regulators"
        st.hardware_id = self.hardware_id
        if self.bus_errors_in_period:
            st.level = DiagnosticStatus.WARN
            st.message = f"{self.bus_errors_in_period} bus errors in the last second: {self.last_bus_error}"
        elif self.guard.vented:
            st.level, st.message = DiagnosticStatus.OK, "vented (no valid command)"
        else:
            st.level, st.message = DiagnosticStatus.OK, "running"
        vals = {"vented": self.guard.vented, "commands_accepted": c.accepted,
                "commands_rejected": c.rejected, "commands_clamped": c.clamped,
                "watchdog_vents": c.watchdog_vents, "bus_errors": self.bus_errors,
                "setpoints_pa": [round(float(x), 1) for x in self.guard.applied],
                "last_rejection": self.guard.last_error or ""}
        st.values = [KeyValue(key=k, value=str(v)) for k, v in vals.items()]
        self.bus_errors_in_period = 0
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = self.get_clock().now().to_msg()
        self.pub_diag.publish(arr)

    def vent_and_close(self) -> None:
        """Write 0 Pa to every channel (3 tries) and release the hardware. Idempotent."""
        if self._closed:
            return
        self._closed = True
        zeros = self.guard.vent()
        for _ in range(3):
            try:
                self.backend.write_setpoints(zeros)
                break
            except OSError as exc:
                self.last_bus_error = str(exc)
        try:
            self.backend.close()
        except OSError:
            pass


def _vent(node: PressureRegulatorsNode) -> None:
    """The safe output, in ``finally`` of :func:`main`: vent every channel to 0 Pa, close, log it."""
    node.vent_and_close()
    note = "vented all channels to 0 Pa and closed the backend"
    if rclpy.ok():
        node.get_logger().info(note)
    else:  # context already shut down by the signal: no /rosout any more
        print(f"[pressure_regulators] {note}", file=sys.stderr)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``pressure_regulators``; returns the exit status.

    2 on a bad parameter or configuration file, 1 when the hardware cannot be opened; the
    channels are vented to 0 Pa on every exit after the node started (signal, exception).
    """
    return run_node("pressure_regulators", PressureRegulatorsNode,
                    lambda: USAGE_HEAD + describe(RegulatorParams), args, cleanup=_vent)


if __name__ == "__main__":
    sys.exit(main())
