"""Emulated hardware at register/byte level, for tests and hardware-in-the-loop emulation.

- :class:`FakeMCP4728`, :class:`FakeADS1115`: the converters' command sets and registers.
- :class:`FakeRegulatorBank`: first-order proportional regulators (time constant, pressure
  limits, resolution, noise) between a set-point voltage and an analog output voltage.
- :class:`FakeRegulatorBoard`: DACs -> amplifier -> regulators -> divider -> ADCs on a
  :class:`~soft_drivers.core.i2c.FakeSMBus`, plus a :class:`FakeSerialBridge` on the same bank.
- :class:`FakeMPU6050` / :class:`FakeMPU6050Bus`: the MPU-6050 register map, driven by a
  settable orientation, angular velocity and acceleration (from a simulated plant), with noise.

Hooks for simulated physics: ``FakeRegulatorBank.add_listener(fn)`` is called with
``(t [s], setpoints [Pa])`` whenever an input changes, and ``FakeRegulatorBank.pressures_pa()``
gives the regulators' output pressures [Pa] for a simulated plant to apply;
``FakeMPU6050.set_motion(...)`` sets what the IMU senses.
"""

from __future__ import annotations

import errno
import math
import time
from collections.abc import Callable, Sequence

import numpy as np

from soft_drivers.core import mpu6050 as mpu
from soft_drivers.core import serial_protocol as sp
from soft_drivers.core.calibration import LinearMap
from soft_drivers.core.chips import ADS1115_DATA_RATES, ADS1115_PGA_FSR_V, MCP4728_INTERNAL_VREF_V
from soft_drivers.core.i2c import FakeSMBus, RegisterFileDevice

Clock = Callable[[], float]


# ------------------------------------------------------------------------------------------
# Regulator model
# ------------------------------------------------------------------------------------------
class FakeRegulatorBank:
    """``n`` proportional pressure regulators with first-order dynamics.

    Channel k: set-point voltage u_k [V] -> target p*_k = ``setpoint_map.to_pa(u_k)`` clipped to
    [p_min, p_max] [Pa] and rounded to ``resolution_pa``; the output pressure follows
    dp/dt = (p* - p) / time_constant (exact discretisation; time_constant 0 = instantaneous);
    the analog output is ``feedback_map.to_volts(p + noise)`` clipped to ``output_volts_range``.
    Time is ``clock()`` [s]; the state advances lazily at each access.
    """

    def __init__(
        self,
        n: int,
        time_constant: float = 0.05,
        p_min: float = -100_000.0,
        p_max: float = 100_000.0,
        resolution_pa: float = 0.0,
        noise_pa: float = 0.0,
        setpoint_map: LinearMap | None = None,
        feedback_map: LinearMap | None = None,
        output_volts_range: tuple[float, float] = (0.0, 10.0),
        clock: Clock = time.monotonic,
        seed: int = 0,
    ) -> None:
        if time_constant < 0.0:
            raise ValueError(f"time_constant must be >= 0, got {time_constant}")
        self.n = int(n)
        self.time_constant = float(time_constant)
        self.p_min, self.p_max = float(p_min), float(p_max)
        self.resolution_pa = float(resolution_pa)
        self.noise_pa = float(noise_pa)
        self.setpoint_map = setpoint_map or LinearMap()
        self.feedback_map = feedback_map or LinearMap()
        self.output_volts_range = output_volts_range
        self.clock = clock
        self._rng = np.random.default_rng(seed)
        self.input_volts = np.zeros(self.n)  # unpowered input: 0 V (= -100 kPa on a VEAB!)
        self._target = self._compute_target()
        self._p = np.zeros(self.n)
        self._t = clock()
        self._listeners: list[Callable[[float, np.ndarray], None]] = []
        self.input_writes = 0

    def add_listener(self, fn: Callable[[float, np.ndarray], None]) -> None:
        """Call ``fn(t [s], setpoints [Pa] (n,))`` whenever an input voltage changes."""
        self._listeners.append(fn)

    def setpoints_pa(self) -> np.ndarray:
        """(n,) target pressures [Pa] the regulators are currently commanded to."""
        return self._target.copy()

    def _compute_target(self) -> np.ndarray:
        p = np.clip(self.setpoint_map.to_pa(self.input_volts), self.p_min, self.p_max)
        if self.resolution_pa > 0.0:
            p = np.round(p / self.resolution_pa) * self.resolution_pa
        return p

    def _advance(self) -> float:
        now = self.clock()
        dt = max(0.0, now - self._t)
        target = self._target
        if self.time_constant <= 0.0:
            self._p = target
        elif dt > 0.0:
            self._p = target + (self._p - target) * math.exp(-dt / self.time_constant)
        self._t = now
        return now

    def set_input_volts(self, channel: int, volts: float) -> None:
        """Set the set-point input voltage [V] of one channel (from a DAC/amplifier)."""
        self.set_inputs({channel: volts})

    def set_inputs(self, volts_by_channel: dict[int, float]) -> None:
        """Set several input voltages [V] at once (one update of listeners and the state file)."""
        self._advance()
        changed = False
        for ch, v in volts_by_channel.items():
            if 0 <= ch < self.n and self.input_volts[ch] != v:
                self.input_volts[ch] = float(v)
                changed = True
        self.input_writes += 1
        if changed:
            self._target = self._compute_target()
            t, sp_pa = self.clock(), self.setpoints_pa()
            for fn in self._listeners:
                fn(t, sp_pa)

    def pressures_pa(self) -> np.ndarray:
        """(n,) true output pressures [Pa] now (for a simulated plant to apply)."""
        self._advance()
        return self._p.copy()

    def output_volts(self, channel: int) -> float:
        """Analog pressure output [V] of one channel now (with noise)."""
        self._advance()
        p = self._p[channel]
        if self.noise_pa > 0.0:
            p += self._rng.normal(0.0, self.noise_pa)
        lo, hi = self.output_volts_range
        return min(max(float(self.feedback_map.to_volts(p)), lo), hi)


# ------------------------------------------------------------------------------------------
# Converters
# ------------------------------------------------------------------------------------------
class FakeMCP4728:
    """MCP4728 command set: Fast Write, Multi-Write, Sequential/Single Write (EEPROM),
    Write VREF/Gain/Power-Down, 24-byte read-back. LDAC is taken as tied low.

    ``on_output(channel, volts)`` receives each analog output [V] when it is updated.
    """

    def __init__(self, a2a1a0: int = 0, vdd: float = 5.0,
                 on_output: Callable[[dict[int, float]], None] | None = None) -> None:
        self.a2a1a0 = a2a1a0 & 0x7
        self.vdd = float(vdd)
        self.on_output = on_output
        # Input registers and EEPROM per channel: [code, vref, pd, gain] (factory: VDD ref, gain 1)
        self.reg = [[0, 0, 0, 0] for _ in range(4)]
        self.eeprom = [[0, 0, 0, 0] for _ in range(4)]
        self.commands: list[str] = []

    def volts(self, ch: int) -> float:
        """Analog output [V] of channel ch (0 when powered down)."""
        code, vref, pd, gain = self.reg[ch]
        if pd:
            return 0.0
        full = MCP4728_INTERNAL_VREF_V * (2 if gain else 1) if vref else self.vdd
        return code * full / 4096.0

    def _emit(self, channels: Sequence[int]) -> None:
        if self.on_output is not None and channels:
            self.on_output({ch: self.volts(ch) for ch in channels})

    def i2c_write(self, data: bytes) -> None:
        if not data:
            return
        b0 = data[0]
        if b0 & 0xC0 == 0x00:  # Fast Write: pairs (00 PD1 PD0 D11..D8, D7..D0) for A, B, C, D
            self.commands.append("fast")
            updated = []
            for ch in range(min(4, len(data) // 2)):
                hi, lo = data[2 * ch], data[2 * ch + 1]
                if hi & 0xC0:
                    raise OSError(errno.EREMOTEIO, "MCP4728: bad fast-write byte")
                self.reg[ch][0] = ((hi & 0x0F) << 8) | lo
                self.reg[ch][2] = (hi >> 4) & 0x3
                updated.append(ch)
            self._emit(updated)
        elif b0 & 0xF8 == 0x40:  # Multi-Write: groups (cmd, cfg, lo)
            self.commands.append("multi")
            updated = []
            for i in range(0, len(data) - 2, 3):
                cmd, cfg, lo = data[i], data[i + 1], data[i + 2]
                if cmd & 0xF8 != 0x40:
                    raise OSError(errno.EREMOTEIO, "MCP4728: bad multi-write command byte")
                ch = (cmd >> 1) & 0x3
                self.reg[ch] = [((cfg & 0x0F) << 8) | lo, cfg >> 7, (cfg >> 5) & 0x3, (cfg >> 4) & 0x1]
                updated.append(ch)
            self._emit(updated)
        elif b0 & 0xF8 in (0x50, 0x58):  # Sequential (to D) / Single write, also to EEPROM
            self.commands.append("sequential" if b0 & 0xF8 == 0x50 else "single")
            ch0 = (b0 >> 1) & 0x3
            last = 3 if b0 & 0xF8 == 0x50 else ch0
            updated = []
            for j, ch in enumerate(range(ch0, last + 1)):
                if 2 + 2 * j >= len(data):
                    break
                cfg, lo = data[1 + 2 * j], data[2 + 2 * j]
                self.reg[ch] = [((cfg & 0x0F) << 8) | lo, cfg >> 7, (cfg >> 5) & 0x3, (cfg >> 4) & 0x1]
                self.eeprom[ch] = list(self.reg[ch])
                updated.append(ch)
            self._emit(updated)
        elif b0 & 0xF0 == 0x80:  # VREF bits VA VB VC VD
            self.commands.append("vref")
            for ch in range(4):
                self.reg[ch][1] = (b0 >> (3 - ch)) & 1
            self._emit(range(4))
        elif b0 & 0xF0 == 0xC0:  # gain bits GA GB GC GD
            self.commands.append("gain")
            for ch in range(4):
                self.reg[ch][3] = (b0 >> (3 - ch)) & 1
            self._emit(range(4))
        elif b0 & 0xF0 == 0xA0 and len(data) >= 2:  # power-down bits
            self.commands.append("power_down")
            pds = [(b0 >> 2) & 3, b0 & 3, (data[1] >> 6) & 3, (data[1] >> 4) & 3]
            for ch in range(4):
                self.reg[ch][2] = pds[ch]
            self._emit(range(4))
        else:
            raise OSError(errno.EREMOTEIO, f"MCP4728: unsupported command 0x{b0:02x}")

    def _triplet(self, ch: int, r: list[int], eeprom: bool) -> list[int]:
        code, vref, pd, gain = r
        status = 0x80 | 0x40 | (ch << 4) | (0x08 if eeprom else 0) | self.a2a1a0  # RDY, POR set
        return [status, (vref << 7) | (pd << 5) | (gain << 4) | (code >> 8), code & 0xFF]

    def i2c_read(self, length: int) -> bytes:
        out: list[int] = []
        for ch in range(4):
            out += self._triplet(ch, self.reg[ch], False) + self._triplet(ch, self.eeprom[ch], True)
        return bytes((out * ((length // 24) + 1))[:length])


class FakeADS1115:
    """ADS1115 registers: conversion, config (OS, MUX, PGA, MODE, DR, comparator), thresholds.

    ``analog_in(mux) -> volts`` gives the input voltage [V] of a MUX setting (single-ended
    AIN0..3 = MUX 4..7; differential MUX 0..3 use the difference of two inputs).
    ``conversion_time`` [s] (default 0: instantaneous) keeps OS = 0 after a start for that long.
    """

    def __init__(self, analog_in: Callable[[int], float], clock: Clock = time.monotonic,
                 conversion_time: float | None = 0.0) -> None:
        self.analog_in = analog_in
        self.clock = clock
        self.conversion_time = conversion_time
        self.pointer = 0
        self.regs = {0: 0x0000, 1: 0x8583, 2: 0x8000, 3: 0x7FFF}
        self._busy_until = 0.0
        self.conversions = 0

    _FSR_BY_PGA = {v: k for k, v in ADS1115_PGA_FSR_V.items()}

    @classmethod
    def _fsr(cls, config: int) -> float:
        return cls._FSR_BY_PGA.get((config >> 9) & 0x7, 0.256)

    def _mux_volts(self, mux: int) -> float:
        if mux >= 4:
            return self.analog_in(mux - 4)
        pos, neg = [(0, 1), (0, 3), (1, 3), (2, 3)][mux]
        return self.analog_in(pos) - self.analog_in(neg)

    def _convert(self) -> None:
        cfg = self.regs[1]
        fsr = self._fsr(cfg)
        v = self._mux_volts((cfg >> 12) & 0x7)
        counts = min(max(math.floor(v / (fsr / 32768.0)), -32768), 32767)
        self.regs[0] = counts & 0xFFFF
        self.conversions += 1

    def _period(self) -> float:
        if self.conversion_time is not None:
            return self.conversion_time
        rates = {v: k for k, v in ADS1115_DATA_RATES.items()}
        return 1.0 / rates[(self.regs[1] >> 5) & 0x7]

    def i2c_write(self, data: bytes) -> None:
        if not data:
            return
        self.pointer = data[0] & 0x3
        if len(data) >= 3:
            value = (data[1] << 8) | data[2]
            if self.pointer == 1:
                self.regs[1] = value & 0x7FFF | (self.regs[1] & 0x8000)
                single = bool(value & 0x0100)
                if single and value & 0x8000:  # start a single conversion
                    self.regs[1] &= 0x7FFF
                    self._convert()
                    self._busy_until = self.clock() + self._period()
                elif not single:
                    self.regs[1] &= 0x7FFF
                    self._convert()
            elif self.pointer in (2, 3):
                self.regs[self.pointer] = value

    def i2c_read(self, length: int) -> bytes:
        if self.pointer == 1:
            busy = bool(self.regs[1] & 0x0100) and self.clock() < self._busy_until
            value = (self.regs[1] & 0x7FFF) | (0 if busy else 0x8000)
        else:
            if self.pointer == 0 and not self.regs[1] & 0x0100:  # continuous: fresh sample
                self._convert()
            value = self.regs[self.pointer]
        return bytes([(value >> 8) & 0xFF, value & 0xFF] * ((length + 1) // 2))[:length]


class FakeRegulatorBoard:
    """The whole emulated regulator board: MCP4728s and ADS1115s on a FakeSMBus, wired to a
    :class:`FakeRegulatorBank` through the amplifier gain and the divider ratio.

    ``bus`` is what the ``i2c`` backend drives; :meth:`serial_port` gives a serial bridge on the
    same regulators. ``regulators`` is the bank (hooks for a simulated plant).
    """

    def __init__(
        self,
        n_channels: int,
        time_constant: float = 0.05,
        noise_pa: float = 0.0,
        dac_amplifier_gain: float = 2.5,
        adc_divider_ratio: float = 0.4,
        dac_addresses: Sequence[int] = (0x60,),
        adc_addresses: Sequence[int] = (0x48,),
        error_rate: float = 0.0,
        seed: int = 0,
        clock: Clock = time.monotonic,
        setpoint_map: LinearMap | None = None,
        feedback_map: LinearMap | None = None,
        adc_conversion_time: float | None = 0.0,
    ) -> None:
        self.regulators = FakeRegulatorBank(n_channels, time_constant=time_constant, noise_pa=noise_pa,
                                            clock=clock, seed=seed,
                                            setpoint_map=setpoint_map, feedback_map=feedback_map)
        self.bus = FakeSMBus(error_rate=error_rate, seed=seed + 1)
        self.dacs: list[FakeMCP4728] = []
        self.adcs: list[FakeADS1115] = []
        n_dev = (n_channels + 3) // 4
        for d in range(n_dev):
            base = 4 * d

            def on_output(volts: dict[int, float], base: int = base) -> None:
                self.regulators.set_inputs({base + ch: v * dac_amplifier_gain for ch, v in volts.items()})

            def analog_in(ain: int, base: int = base) -> float:
                k = base + ain
                return self.regulators.output_volts(k) * adc_divider_ratio if k < n_channels else 0.0

            dac = FakeMCP4728(a2a1a0=dac_addresses[d] & 0x7, on_output=on_output)
            adc = FakeADS1115(analog_in, clock=clock, conversion_time=adc_conversion_time)
            self.bus.attach(dac_addresses[d], dac)
            self.bus.attach(adc_addresses[d], adc)
            self.dacs.append(dac)
            self.adcs.append(adc)

    def serial_port(self) -> FakeSerialBridge:
        """A serial bridge on the same regulators."""
        return FakeSerialBridge(self.regulators)


# ------------------------------------------------------------------------------------------
# Serial bridge
# ------------------------------------------------------------------------------------------
class FakeSerialBridge:
    """A pyserial-like port with the bridge firmware behind it (protocol: :mod:`serial_protocol`)."""

    FIRMWARE = "fakebridge-1.0"

    def __init__(self, regulators: FakeRegulatorBank, max_mv: int = 10_000) -> None:
        self.regulators = regulators
        self.max_mv = max_mv
        self._rx = bytearray()  # host -> bridge
        self._tx = bytearray()  # bridge -> host
        self.is_open = True
        self.lines: list[bytes] = []

    @property
    def in_waiting(self) -> int:
        return len(self._tx)

    def write(self, data: bytes) -> int:
        if not self.is_open:
            raise OSError(errno.EBADF, "port closed")
        self._rx += data
        while b"\n" in self._rx:
            line, _, rest = bytes(self._rx).partition(b"\n")
            self._rx = bytearray(rest)
            self.lines.append(line)
            self._tx += self._handle(line + b"\n")
        return len(data)

    def _reply(self, with_checksum: bool, *fields: object) -> bytes:
        return sp.format_line(*fields, checksum=with_checksum)

    def _handle(self, line: bytes) -> bytes:
        try:
            payload, chk = sp.split_checksum(line)
        except sp.ProtocolError as exc:
            return self._reply(False, "ERR", "CHK", str(exc).replace(" ", "_")[:40])
        f = payload.decode("ascii", errors="replace").split()
        n = self.regulators.n
        try:
            if not f:
                return self._reply(chk, "ERR", "CMD", "empty")
            if f[0] == "I":
                return self._reply(chk, "ID", self.FIRMWARE, n)
            if f[0] == "R":
                return self._reply(chk, "P", *[int(round(self.regulators.output_volts(k) * 1000.0))
                                              for k in range(n)])
            if f[0] == "S" and len(f) == 3:
                ch, mv = int(f[1]), int(f[2])
                if not (0 <= ch < n and 0 <= mv <= self.max_mv):
                    return self._reply(chk, "ERR", "RANGE", f"{ch}_{mv}")
                self.regulators.set_input_volts(ch, mv / 1000.0)
                return self._reply(chk, "OK")
            if f[0] == "A" and len(f) == n + 1:
                mvs = [int(x) for x in f[1:]]
                if not all(0 <= mv <= self.max_mv for mv in mvs):
                    return self._reply(chk, "ERR", "RANGE", "mV")
                self.regulators.set_inputs({k: mv / 1000.0 for k, mv in enumerate(mvs)})
                return self._reply(chk, "OK")
            return self._reply(chk, "ERR", "CMD", f[0])
        except ValueError:
            return self._reply(chk, "ERR", "ARG", f[0])

    def readline(self) -> bytes:
        i = self._tx.find(b"\n")
        if i < 0:
            out, self._tx = bytes(self._tx), bytearray()
            return out  # like a pyserial timeout: whatever arrived
        out = bytes(self._tx[: i + 1])
        del self._tx[: i + 1]
        return out

    def reset_input_buffer(self) -> None:
        self._tx.clear()

    def close(self) -> None:
        self.is_open = False


# ------------------------------------------------------------------------------------------
# MPU-6050
# ------------------------------------------------------------------------------------------
class FakeMPU6050(RegisterFileDevice):
    """MPU-6050 register map (RM-MPU-6000A rev 4.2) with data registers computed from a motion.

    Reset state: PWR_MGMT_1 = 0x40 (sleep), WHO_AM_I = 0x68. While asleep the data
    registers read 0. Data are sampled at the start of each read transaction so that a burst
    read of 0x3B..0x48 is coherent. Motion (set by :meth:`set_motion`, e.g. from a simulated
    tip): orientation of the sensor frame in the reference frame (unit quaternion w, x, y, z),
    angular velocity [rad/s] in the sensor frame, linear acceleration [m/s^2] in the reference
    frame; the accelerometer senses the specific force R^T (a - g).
    """

    def __init__(
        self,
        gravity: Sequence[float] = (0.0, 0.0, 9.81),
        gyro_bias: Sequence[float] = (0.0, 0.0, 0.0),
        gyro_noise: float = 0.0,
        accel_noise: float = 0.0,
        temperature_c: float = 25.0,
        seed: int = 0,
    ) -> None:
        super().__init__(128)
        self.gravity = np.asarray(gravity, dtype=float)
        self.gyro_bias = np.asarray(gyro_bias, dtype=float)
        self.gyro_noise = float(gyro_noise)  # rad/s std per sample
        self.accel_noise = float(accel_noise)  # m/s^2 std per sample
        self.temperature_c = float(temperature_c)
        self._rng = np.random.default_rng(seed)
        self.q = np.array([1.0, 0.0, 0.0, 0.0])
        self.omega = np.zeros(3)
        self.accel = np.zeros(3)
        self._f_override: np.ndarray | None = None
        self.samples = 0
        self.reset()

    def reset(self) -> None:
        """Power-on reset of the register file."""
        self.regs[:] = bytes(len(self.regs))
        self.regs[mpu.PWR_MGMT_1] = 0x40
        self.regs[mpu.WHO_AM_I] = mpu.WHO_AM_I_VALUE

    def set_motion(self, q_wxyz: Sequence[float] | None = None, omega: Sequence[float] | None = None,
                   accel: Sequence[float] | None = None,
                   specific_force: Sequence[float] | None = None) -> None:
        """Set orientation (w, x, y, z), angular velocity [rad/s, sensor frame], acceleration
        [m/s^2, reference frame]; arguments left None keep their value. ``specific_force``
        [m/s^2, sensor frame] (what an accelerometer senses, e.g. a simulated IMU's
        ``linear_acceleration``) overrides the one computed from orientation and acceleration
        until :meth:`set_motion` is called with ``accel``."""
        if specific_force is not None:
            self._f_override = np.asarray(specific_force, dtype=float)
        if q_wxyz is not None:
            q = np.asarray(q_wxyz, dtype=float)
            self.q = q / np.linalg.norm(q)
        if omega is not None:
            self.omega = np.asarray(omega, dtype=float)
        if accel is not None:
            self.accel = np.asarray(accel, dtype=float)
            self._f_override = None

    def specific_force(self) -> np.ndarray:
        """(3,) what an ideal accelerometer senses [m/s^2] in the sensor frame."""
        from soft_drivers.core.orientation import quat_to_matrix

        if self._f_override is not None:
            return self._f_override.copy()
        return quat_to_matrix(self.q).T @ (self.accel - self.gravity)

    def write_register(self, reg: int, value: int) -> None:
        if reg == mpu.PWR_MGMT_1 and value & 0x80:
            self.reset()
            return
        if reg in (mpu.WHO_AM_I,) or mpu.ACCEL_XOUT_H <= reg <= mpu.GYRO_ZOUT_L:
            return  # read-only
        super().write_register(reg, value)

    def begin_read(self) -> None:
        if self.regs[mpu.PWR_MGMT_1] & 0x40:
            for r in range(mpu.ACCEL_XOUT_H, mpu.GYRO_ZOUT_L + 1):
                self.regs[r] = 0
            return
        a_lsb = mpu.ACCEL_LSB_PER_G[(self.regs[mpu.ACCEL_CONFIG] >> 3) & 3] / mpu.STANDARD_GRAVITY
        g_lsb = mpu.GYRO_LSB_PER_DPS[(self.regs[mpu.GYRO_CONFIG] >> 3) & 3] * 180.0 / math.pi
        f = self.specific_force() + self._rng.normal(0.0, self.accel_noise, 3) * (self.accel_noise > 0)
        w = self.omega + self.gyro_bias + self._rng.normal(0.0, self.gyro_noise, 3) * (self.gyro_noise > 0)
        raw = [*(f * a_lsb), (self.temperature_c - 36.53) * 340.0, *(w * g_lsb)]
        for i, x in enumerate(raw):
            v = min(max(round(float(x)), -32768), 32767) & 0xFFFF
            self.regs[mpu.ACCEL_XOUT_H + 2 * i] = v >> 8
            self.regs[mpu.ACCEL_XOUT_H + 2 * i + 1] = v & 0xFF
        self.samples += 1


class FakeMPU6050Bus(FakeSMBus):
    """A FakeSMBus with one :class:`FakeMPU6050` at ``address`` (``.device``)."""

    def __init__(self, address: int = mpu.MPU6050_DEFAULT_ADDRESS, error_rate: float = 0.0, seed: int = 0,
                 **device_kw: object) -> None:
        super().__init__(error_rate=error_rate, seed=seed)
        self.device = FakeMPU6050(seed=seed + 1, **device_kw)  # type: ignore[arg-type]
        self.attach(address, self.device)
