"""Pressure-regulator backends: set-points [Pa] out, measured pressures [Pa] in.

Backends (chosen by the node's ``backend`` parameter, see :func:`make_backend`):

- ``i2c``: MCP4728 quad 12-bit DAC for the set-points, ADS1115 16-bit ADC for the
  regulators' analog pressure outputs, at register level over smbus2. Channel k uses
  DAC ``dac_addresses[k // 4]`` output k % 4 and ADC ``adc_addresses[k // 4]`` input AIN(k % 4).
- ``serial``: a line protocol to a microcontroller bridge (docs/drivers.md, :mod:`serial_protocol`).
- ``fake``: the ``i2c`` (or ``serial``) backend talking to emulated devices
  (:mod:`fake_devices`), with a first-order regulator model in between.

No rclpy here. All pressures are gauge pressures in Pa, voltages in V.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from soft_drivers.core import serial_protocol as sp
from soft_drivers.core.calibration import RegulatorCalibration
from soft_drivers.core.chips import ADS1115_DATA_RATES, ADS1115_PGA_FSR_V, MCP4728_INTERNAL_VREF_V
from soft_drivers.core.i2c import SMBusLike, open_smbus

BACKENDS = ("i2c", "serial", "fake")


@runtime_checkable
class RegulatorBackend(Protocol):
    """A bank of ``n_channels`` pressure regulators."""

    n_channels: int

    def write_setpoints(self, pressures_pa: np.ndarray) -> None:
        """Command (n_channels,) gauge set-points [Pa]; raises OSError on a bus/link error."""
        ...

    def read_pressures(self) -> np.ndarray:
        """(n_channels,) measured gauge pressures [Pa]; raises OSError on a bus/link error."""
        ...

    def close(self) -> None:
        """Release the bus/port (does not vent: the caller writes zeros first)."""
        ...


# ------------------------------------------------------------------------------------------
# MCP4728 quad 12-bit DAC
# ------------------------------------------------------------------------------------------
MCP4728_DEFAULT_ADDRESS = 0x60
MCP4728_CMD_FAST_WRITE = 0x00  # C2 C1 = 00: 00 PD1 PD0 D11..D8, D7..D0 for channels A, B, C, D
MCP4728_CMD_MULTI_WRITE = 0x40  # 0 1 0 0 0 DAC1 DAC0 /UDAC, then VREF PD1 PD0 Gx D11..D8, D7..D0
MCP4728_CMD_SEQUENTIAL_WRITE = 0x50  # writes input registers and EEPROM from channel DAC1:DAC0 to D
MCP4728_CMD_SINGLE_WRITE = 0x58  # one channel, input register and EEPROM
MCP4728_CMD_WRITE_VREF = 0x80  # 1 0 0 X VA VB VC VD
MCP4728_CMD_WRITE_GAIN = 0xC0  # 1 1 0 X GA GB GC GD
MCP4728_CMD_WRITE_POWER_DOWN = 0xA0  # 1 0 1 X PD1A PD0A PD1B PD0B, PD1C PD0C PD1D PD0D 0 0 0 0


@dataclass(frozen=True)
class MCP4728Channel:
    """One channel as read back from the MCP4728 (input register or EEPROM)."""

    code: int  # 0..4095
    vref_internal: bool
    gain: int  # 1 or 2 (only with the internal reference)
    power_down: int  # 0 = normal, 1..3 = 1k/100k/500k to ground
    ready: bool = True  # RDY/BSY bit (EEPROM write finished)


class MCP4728:
    """MCP4728 driver (datasheet DS22187): configure with Multi-Write, update with Fast Write.

    With the internal reference (2.048 V) and gain 2, full scale is 4.096 V (1 mV/LSB);
    with VDD as reference it is ``vdd`` [V]. The LDAC pin is assumed tied low, so the
    outputs update at the end of each channel's bytes.
    """

    N_OUT = 4

    def __init__(
        self,
        bus: SMBusLike,
        address: int = MCP4728_DEFAULT_ADDRESS,
        vref_internal: bool = True,
        gain: int = 2,
        vdd: float = 5.0,
    ) -> None:
        if gain not in (1, 2):
            raise ValueError(f"MCP4728 gain must be 1 or 2, got {gain}")
        self.bus = bus
        self.address = int(address)
        self.vref_internal = bool(vref_internal)
        self.gain = int(gain)
        self.vdd = float(vdd)

    @property
    def full_scale_v(self) -> float:
        """Output voltage [V] at code 4096 (the maximum code 4095 gives 4095/4096 of it)."""
        return MCP4728_INTERNAL_VREF_V * self.gain if self.vref_internal else self.vdd

    def volts_to_code(self, volts: float) -> int:
        """DAC output voltage [V] -> nearest code, clipped to 0..4095."""
        return min(max(round(float(volts) / self.full_scale_v * 4096.0), 0), 4095)

    def code_to_volts(self, code: int) -> float:
        """Code -> output voltage [V]."""
        return float(code) * self.full_scale_v / 4096.0

    def multi_write(self, codes: Sequence[int], power_down: int = 0) -> None:
        """Multi-Write of channels 0..len(codes)-1 with this driver's VREF/gain (one transaction)."""
        data: list[int] = []
        cfg_hi = (int(self.vref_internal) << 7) | ((power_down & 0x3) << 5) | ((self.gain - 1) << 4)
        for ch, code in enumerate(codes):
            c = int(code) & 0x0FFF
            data += [MCP4728_CMD_MULTI_WRITE | (ch << 1), cfg_hi | (c >> 8), c & 0xFF]  # /UDAC = 0
        self.bus.write_i2c_block_data(self.address, data[0], data[1:])

    def fast_write(self, codes: Sequence[int]) -> None:
        """Fast Write of channels A..D (codes for the first len(codes) channels, power-down normal)."""
        data: list[int] = []
        for code in codes:
            c = int(code) & 0x0FFF
            data += [MCP4728_CMD_FAST_WRITE | (c >> 8), c & 0xFF]
        self.bus.write_i2c_block_data(self.address, data[0], data[1:])

    def write_eeprom(self, codes: Sequence[int]) -> None:
        """Sequential Write from channel A: input registers *and* EEPROM (power-on values).

        Program the 0 Pa codes once so that the regulators vent when the board powers up
        before the driver runs. EEPROM writes take ~50 ms and wear out: not for the control loop.
        """
        data: list[int] = [MCP4728_CMD_SEQUENTIAL_WRITE]  # DAC1 DAC0 = 00 (start at A), /UDAC = 0
        cfg_hi = (int(self.vref_internal) << 7) | ((self.gain - 1) << 4)
        for code in codes:
            c = int(code) & 0x0FFF
            data += [cfg_hi | (c >> 8), c & 0xFF]
        self.bus.write_i2c_block_data(self.address, data[0], data[1:])

    def read_channels(self) -> tuple[list[MCP4728Channel], list[MCP4728Channel]]:
        """Read the 24-byte status: (input registers, EEPROM), 4 channels each."""
        from smbus2 import i2c_msg

        msg = i2c_msg.read(self.address, 24)
        self.bus.i2c_rdwr(msg)
        raw = list(msg)
        regs: list[MCP4728Channel] = []
        eeprom: list[MCP4728Channel] = []
        for ch in range(4):
            for j, out in ((0, regs), (3, eeprom)):
                st, hi, lo = raw[6 * ch + j: 6 * ch + j + 3]
                out.append(
                    MCP4728Channel(
                        code=((hi & 0x0F) << 8) | lo,
                        vref_internal=bool(hi & 0x80),
                        gain=2 if hi & 0x10 else 1,
                        power_down=(hi >> 5) & 0x3,
                        ready=bool(st & 0x80),
                    )
                )
        return regs, eeprom

    def configure(self, codes: Sequence[int]) -> None:
        """Set VREF/gain/power-down of all four channels and their initial codes, then verify."""
        full = list(codes) + [0] * (self.N_OUT - len(codes))
        self.multi_write(full[: self.N_OUT])
        regs, _ = self.read_channels()
        for ch, r in enumerate(regs):
            if r.vref_internal != self.vref_internal or (self.vref_internal and r.gain != self.gain):
                raise OSError(f"MCP4728 0x{self.address:02x} channel {ch}: configuration did not take ({r})")


# ------------------------------------------------------------------------------------------
# ADS1115 16-bit ADC
# ------------------------------------------------------------------------------------------
ADS1115_DEFAULT_ADDRESS = 0x48
ADS1115_REG_CONVERSION = 0x00
ADS1115_REG_CONFIG = 0x01
ADS1115_REG_LO_THRESH = 0x02
ADS1115_REG_HI_THRESH = 0x03
ADS1115_OS = 0x8000  # write: start a single conversion; read: 1 = idle (conversion done)
ADS1115_MODE_SINGLE = 0x0100
ADS1115_COMP_QUE_DISABLE = 0x0003


def ads1115_config_word(
    channel: int, fsr_v: float, data_rate: int, single_shot: bool, start: bool
) -> int:
    """Config register value for single-ended AINx vs GND (MUX 100 + channel), comparator off."""
    if not 0 <= channel <= 3:
        raise ValueError(f"ADS1115 channel {channel} outside 0..3")
    if fsr_v not in ADS1115_PGA_FSR_V:
        raise ValueError(f"ADS1115 full-scale {fsr_v} V not one of {sorted(ADS1115_PGA_FSR_V)}")
    if data_rate not in ADS1115_DATA_RATES:
        raise ValueError(f"ADS1115 data rate {data_rate} SPS not one of {sorted(ADS1115_DATA_RATES)}")
    word = ((0x4 | channel) << 12) | (ADS1115_PGA_FSR_V[fsr_v] << 9) | (ADS1115_DATA_RATES[data_rate] << 5)
    word |= ADS1115_COMP_QUE_DISABLE
    if single_shot:
        word |= ADS1115_MODE_SINGLE
    if start:
        word |= ADS1115_OS
    return word


class ADS1115:
    """ADS1115 driver (datasheet SBAS444): single-ended reads with PGA, single-shot or continuous.

    Single-shot: write config with OS=1, poll OS until the conversion is done, read the
    conversion register. Continuous: on a MUX change write the config and wait one
    conversion period (+10 %) before reading; otherwise read the latest conversion.
    """

    def __init__(
        self,
        bus: SMBusLike,
        address: int = ADS1115_DEFAULT_ADDRESS,
        fsr_v: float = 4.096,
        data_rate: int = 860,
        mode: str = "single_shot",
        sleep: Callable[[float], None] = time.sleep,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if mode not in ("single_shot", "continuous"):
            raise ValueError(f"ADS1115 mode must be single_shot or continuous, got {mode!r}")
        ads1115_config_word(0, fsr_v, data_rate, True, False)  # validates
        self.bus = bus
        self.address = int(address)
        self.fsr_v = float(fsr_v)
        self.data_rate = int(data_rate)
        self.mode = mode
        self._sleep = sleep
        self._clock = clock
        self._cont_channel: int | None = None

    @property
    def lsb_v(self) -> float:
        """Volts per count [V]."""
        return self.fsr_v / 32768.0

    def write_register(self, reg: int, value: int) -> None:
        """Write a 16-bit register, MSB first."""
        self.bus.write_i2c_block_data(self.address, reg, [(value >> 8) & 0xFF, value & 0xFF])

    def read_register(self, reg: int) -> int:
        """Read a 16-bit register (MSB first) as an unsigned integer."""
        hi, lo = self.bus.read_i2c_block_data(self.address, reg, 2)
        return (hi << 8) | lo

    def read_counts(self, channel: int) -> int:
        """Signed conversion result (-32768..32767) of AIN``channel`` vs GND."""
        period = 1.0 / self.data_rate
        if self.mode == "single_shot":
            self.write_register(ADS1115_REG_CONFIG, ads1115_config_word(channel, self.fsr_v, self.data_rate,
                                                                        True, True))
            deadline = self._clock() + 3.0 * period + 0.005
            while not self.read_register(ADS1115_REG_CONFIG) & ADS1115_OS:
                if self._clock() > deadline:
                    raise TimeoutError(f"ADS1115 0x{self.address:02x}: conversion did not finish")
                self._sleep(min(period / 4.0, 0.0005))
        elif self._cont_channel != channel:
            self.write_register(ADS1115_REG_CONFIG, ads1115_config_word(channel, self.fsr_v, self.data_rate,
                                                                        False, False))
            self._cont_channel = channel
            self._sleep(1.1 * period + 0.0002)
        raw = self.read_register(ADS1115_REG_CONVERSION)
        return raw - 0x10000 if raw & 0x8000 else raw

    def read_volts(self, channel: int) -> float:
        """Input voltage [V] of AIN``channel`` vs GND."""
        return self.read_counts(channel) * self.lsb_v


# ------------------------------------------------------------------------------------------
# Backends
# ------------------------------------------------------------------------------------------
class I2CRegulatorBackend:
    """MCP4728 + ADS1115 backend (one DAC and one ADC per 4 channels)."""

    def __init__(
        self,
        bus: SMBusLike,
        calibration: RegulatorCalibration,
        dac_addresses: Sequence[int] = (MCP4728_DEFAULT_ADDRESS,),
        adc_addresses: Sequence[int] = (ADS1115_DEFAULT_ADDRESS,),
        adc_fsr_v: float = 4.096,
        adc_data_rate: int = 860,
        adc_mode: str = "single_shot",
        dac_vref_internal: bool = True,
        dac_gain: int = 2,
        dac_vdd: float = 5.0,
    ) -> None:
        n = calibration.n_channels
        n_dev = (n + 3) // 4
        if len(dac_addresses) < n_dev or len(adc_addresses) < n_dev:
            raise ValueError(f"{n} channels need {n_dev} DAC and ADC addresses, got {list(dac_addresses)}, "
                             f"{list(adc_addresses)}")
        self.n_channels = n
        self.bus = bus
        self.cal = calibration
        self.dacs = [MCP4728(bus, a, dac_vref_internal, dac_gain, dac_vdd) for a in dac_addresses[:n_dev]]
        self.adcs = [ADS1115(bus, a, adc_fsr_v, adc_data_rate, adc_mode) for a in adc_addresses[:n_dev]]
        self._configured = False

    def _codes(self, pressures_pa: np.ndarray) -> list[list[int]]:
        volts = self.cal.setpoint_volts(np.asarray(pressures_pa, dtype=float)) / self.cal.dac_amplifier_gain
        vent = self.cal.setpoint_volts(np.zeros(self.n_channels)) / self.cal.dac_amplifier_gain
        out = []
        for d, dac in enumerate(self.dacs):
            codes = []
            for j in range(4):
                k = 4 * d + j
                codes.append(dac.volts_to_code(volts[k] if k < self.n_channels else vent[0]))
            out.append(codes)
        return out

    def program_power_on_vent(self) -> None:
        """Store the 0 Pa set-point in every DAC's EEPROM (run once per board, see docs/drivers.md)."""
        for dac, codes in zip(self.dacs, self._codes(np.zeros(self.n_channels)), strict=True):
            dac.write_eeprom(codes)

    def configure(self, pressures_pa: np.ndarray | None = None) -> None:
        """Configure every DAC (reference, gain) with the given (default: 0 Pa) set-points."""
        p = np.zeros(self.n_channels) if pressures_pa is None else pressures_pa
        for dac, codes in zip(self.dacs, self._codes(p), strict=True):
            dac.configure(codes)
        self._configured = True

    def write_setpoints(self, pressures_pa: np.ndarray) -> None:
        if not self._configured:
            self.configure(pressures_pa)
            return
        for dac, codes in zip(self.dacs, self._codes(pressures_pa), strict=True):
            dac.fast_write(codes)

    def read_volts(self) -> np.ndarray:
        """(n,) regulator output voltages [V] (ADC voltage / divider ratio)."""
        v = np.empty(self.n_channels)
        for k in range(self.n_channels):
            v[k] = self.adcs[k // 4].read_volts(k % 4) / self.cal.adc_divider_ratio
        return v

    def read_pressures(self) -> np.ndarray:
        return self.cal.feedback_pa(self.read_volts())

    def close(self) -> None:
        self.bus.close()


class SerialPortLike(Protocol):
    """The pyserial ``Serial`` calls used by :class:`SerialRegulatorBackend`."""

    def write(self, data: bytes) -> int | None: ...

    def readline(self) -> bytes: ...

    def reset_input_buffer(self) -> None: ...

    def close(self) -> None: ...


class SerialRegulatorBackend:
    """Microcontroller bridge over a serial line (protocol in :mod:`serial_protocol`).

    The bridge speaks regulator-terminal millivolts; calibration to Pa happens here.
    """

    def __init__(
        self, port: SerialPortLike, calibration: RegulatorCalibration, checksum: bool = False
    ) -> None:
        self.port = port
        self.cal = calibration
        self.n_channels = calibration.n_channels
        self.checksum = checksum
        self.port.reset_input_buffer()
        ident = self._transact(sp.format_line("I", checksum=checksum))
        if ident[0] != "ID" or len(ident) < 3:
            raise OSError(f"serial bridge: unexpected identify reply {ident!r}")
        self.firmware = ident[1]
        if int(ident[2]) < self.n_channels:
            raise OSError(f"serial bridge has {ident[2]} channels, {self.n_channels} configured")

    def _transact(self, line: bytes) -> list[str]:
        """Send one line, return the fields of the reply; a late reply from an earlier timed-out
        request is discarded first so that requests and replies cannot get out of step."""
        self.port.reset_input_buffer()
        self.port.write(line)
        reply = self.port.readline()
        if not reply:
            raise TimeoutError("serial bridge: no reply (timeout)")
        try:
            fields = sp.parse_line(reply)
        except sp.ProtocolError as exc:
            raise OSError(f"serial bridge: {exc}") from exc
        if not fields:
            raise OSError("serial bridge: empty reply")
        if fields[0] == "ERR":
            raise OSError(f"serial bridge error: {' '.join(fields[1:])}")
        return fields

    def write_setpoints(self, pressures_pa: np.ndarray) -> None:
        mv = np.rint(self.cal.setpoint_volts(np.asarray(pressures_pa, dtype=float)) * 1000.0).astype(int)
        fields = self._transact(sp.format_line("A", *[int(x) for x in mv], checksum=self.checksum))
        if fields != ["OK"]:
            raise OSError(f"serial bridge: unexpected reply {fields!r} to A")

    def read_volts(self) -> np.ndarray:
        """(n,) regulator output voltages [V]."""
        fields = self._transact(sp.format_line("R", checksum=self.checksum))
        if fields[0] != "P" or len(fields) - 1 < self.n_channels:
            raise OSError(f"serial bridge: unexpected reply {fields!r} to R")
        return np.array([int(x) for x in fields[1: 1 + self.n_channels]], dtype=float) / 1000.0

    def read_pressures(self) -> np.ndarray:
        return self.cal.feedback_pa(self.read_volts())

    def close(self) -> None:
        self.port.close()


# ------------------------------------------------------------------------------------------
# Factory
# ------------------------------------------------------------------------------------------
def make_backend(
    backend: str, calibration: RegulatorCalibration, options: Mapping[str, Any] | None = None
) -> tuple[RegulatorBackend, Any]:
    """Create a backend by name; returns (backend, fake) where ``fake`` is the emulated
    hardware (:class:`fake_devices.FakeRegulatorBoard`) for ``fake`` and None otherwise.

    ``options`` (all optional): ``i2c_bus``, ``dac_addresses``, ``adc_addresses``, ``adc_fsr_v``,
    ``adc_data_rate``, ``adc_mode``, ``serial_port``, ``serial_baud``, ``serial_timeout``,
    ``serial_checksum``, and for ``fake``: ``fake_transport`` (``i2c``|``serial``),
    ``fake_time_constant`` [s], ``fake_noise_pa`` [Pa], ``fake_error_rate``,
    ``fake_seed``.
    """
    o = dict(options or {})
    i2c_kw = dict(
        dac_addresses=tuple(o.get("dac_addresses", (MCP4728_DEFAULT_ADDRESS,))),
        adc_addresses=tuple(o.get("adc_addresses", (ADS1115_DEFAULT_ADDRESS,))),
        adc_fsr_v=float(o.get("adc_fsr_v", 4.096)),
        adc_data_rate=int(o.get("adc_data_rate", 860)),
        adc_mode=str(o.get("adc_mode", "single_shot")),
    )
    checksum = bool(o.get("serial_checksum", False))
    transport = str(o.get("fake_transport", "i2c"))
    n_dev = (calibration.n_channels + 3) // 4
    if backend == "i2c" or (backend == "fake" and transport == "i2c"):
        if len(i2c_kw["dac_addresses"]) < n_dev or len(i2c_kw["adc_addresses"]) < n_dev:
            raise ValueError(f"{calibration.n_channels} channels need {n_dev} MCP4728 and {n_dev} ADS1115 "
                             f"addresses (dac_addresses, adc_addresses), got {list(i2c_kw['dac_addresses'])} "
                             f"and {list(i2c_kw['adc_addresses'])}")
    elif backend == "fake":  # serial bridge emulation: the I2C side of the board is not used
        i2c_kw["dac_addresses"] = tuple(0x60 + d for d in range(n_dev))
        i2c_kw["adc_addresses"] = tuple(0x48 + d for d in range(n_dev))
    if backend == "i2c":
        return I2CRegulatorBackend(open_smbus(int(o.get("i2c_bus", 1))), calibration, **i2c_kw), None
    if backend == "serial":
        import serial

        port = serial.Serial(str(o.get("serial_port", "/dev/ttyACM0")), int(o.get("serial_baud", 115200)),
                             timeout=float(o.get("serial_timeout", 0.05)))
        return SerialRegulatorBackend(port, calibration, checksum=checksum), None
    if backend == "fake":
        from soft_drivers.core.fake_devices import FakeRegulatorBoard

        board = FakeRegulatorBoard(
            n_channels=calibration.n_channels,
            time_constant=float(o.get("fake_time_constant", 0.05)),
            noise_pa=float(o.get("fake_noise_pa", 0.0)),
            dac_amplifier_gain=calibration.dac_amplifier_gain,
            adc_divider_ratio=calibration.adc_divider_ratio,
            dac_addresses=i2c_kw["dac_addresses"],
            adc_addresses=i2c_kw["adc_addresses"],
            error_rate=float(o.get("fake_error_rate", 0.0)),
            seed=int(o.get("fake_seed", 0)),
        )
        if transport == "i2c":
            return I2CRegulatorBackend(board.bus, calibration, **i2c_kw), board
        if transport == "serial":
            return SerialRegulatorBackend(board.serial_port(), calibration, checksum=checksum), board
        raise ValueError(f"fake_transport must be i2c or serial, got {transport!r}")
    raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
