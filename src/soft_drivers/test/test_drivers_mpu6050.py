"""MPU-6050 driver on the emulated register map: configuration, scaling, bias, filter, bus errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from soft_drivers.core import mpu6050 as mpu
from soft_drivers.core.fake_devices import FakeMPU6050Bus
from soft_drivers.core.orientation import (
    ComplementaryFilter,
    quat_from_rotvec,
    quat_from_two_vectors,
    quat_multiply,
    quat_to_matrix,
    tilt_error,
)

pytestmark = pytest.mark.no_rclpy  # ROS blocked at import and while the tests run

NO_SLEEP = {"sleep": lambda s: None}


def make(config: mpu.MPU6050Config | None = None, **kw) -> tuple[FakeMPU6050Bus, mpu.MPU6050]:
    bus = FakeMPU6050Bus(**kw)
    dev = mpu.MPU6050(bus, config, **NO_SLEEP)
    return bus, dev


def test_initialize_writes_registers() -> None:
    cfg = mpu.MPU6050Config(accel_range_g=8, gyro_range_dps=1000, dlpf_cfg=2, sample_rate_hz=250.0)
    bus, dev = make(cfg)
    regs = bus.device.regs
    assert regs[mpu.PWR_MGMT_1] & 0x40  # asleep after power-on
    dev.initialize()
    assert regs[mpu.PWR_MGMT_1] == 0x01  # awake, PLL with X gyro
    assert regs[mpu.SMPLRT_DIV] == 3  # 1 kHz / (1 + 3) = 250 Hz
    assert regs[mpu.CONFIG] == 2
    assert regs[mpu.GYRO_CONFIG] == 2 << 3
    assert regs[mpu.ACCEL_CONFIG] == 2 << 3


def test_sleeping_chip_reads_zero_and_reset_sleeps() -> None:
    bus, dev = make()
    a, _, g = dev.read_raw()
    assert not a.any() and not g.any()
    dev.initialize()
    assert np.linalg.norm(dev.read().accel) == pytest.approx(9.81, abs=0.01)
    bus.write_byte_data(0x68, mpu.PWR_MGMT_1, 0x80)  # DEVICE_RESET
    assert bus.read_byte_data(0x68, mpu.PWR_MGMT_1) == 0x40


def test_who_am_i_mismatch() -> None:
    bus, dev = make()
    bus.device.regs[mpu.WHO_AM_I] = 0x70  # an MPU-6500 answers 0x70
    with pytest.raises(OSError, match="WHO_AM_I"):
        dev.initialize()


@pytest.mark.parametrize("accel_range_g", mpu.ACCEL_RANGES_G)
@pytest.mark.parametrize("gyro_range_dps", mpu.GYRO_RANGES_DPS)
def test_scaling_to_si(accel_range_g: int, gyro_range_dps: int) -> None:
    cfg = mpu.MPU6050Config(accel_range_g=accel_range_g, gyro_range_dps=gyro_range_dps)
    bus, dev = make(cfg, gravity=(0.0, 0.0, 9.81))
    dev.initialize()
    q = quat_from_rotvec(np.array([0.3, -0.2, 0.1]))
    omega = np.array([1.0, -2.0, 0.5])  # rad/s, within +-250 deg/s = 4.36 rad/s
    bus.device.set_motion(q_wxyz=q, omega=omega, accel=(0.5, 0.0, -1.0))
    s = dev.read()
    expected_f = quat_to_matrix(q).T @ (np.array([0.5, 0.0, -1.0]) - np.array([0.0, 0.0, 9.81]))
    assert s.accel == pytest.approx(expected_f, abs=cfg.accel_scale)
    assert s.gyro == pytest.approx(omega, abs=cfg.gyro_scale)
    assert s.temperature_c == pytest.approx(25.0, abs=0.01)


def test_saturation_at_full_scale() -> None:
    bus, dev = make(mpu.MPU6050Config(gyro_range_dps=250))
    dev.initialize()
    bus.device.set_motion(omega=(10.0, 0.0, 0.0))  # 573 deg/s > 250
    assert dev.read().gyro[0] == pytest.approx(math.radians(32767 / 131.0), rel=1e-6)


def test_burst_read_is_one_transaction() -> None:
    bus, dev = make()
    dev.initialize()
    n0, s0 = bus.transactions, bus.device.samples
    dev.read()
    assert bus.transactions - n0 == 1 and bus.device.samples - s0 == 1


def test_gyro_bias_estimate() -> None:
    bias = np.array([0.02, -0.01, 0.005])
    bus, dev = make(gyro_bias=bias, gyro_noise=0.003, seed=3)
    dev.initialize()
    est, sd = dev.estimate_gyro_bias(400, period=0.0)
    assert est == pytest.approx(bias, abs=4 * 0.003 / math.sqrt(400) + dev.config.gyro_scale)
    assert sd == pytest.approx([0.003] * 3, rel=0.25)
    assert np.abs(dev.read().gyro).max() < 0.015  # bias removed from later samples


def test_gyro_bias_estimate_survives_bus_errors() -> None:
    bus, dev = make(gyro_bias=(0.01, 0.0, 0.0))
    dev.initialize()
    bus.inject_errors(5)
    est, _ = dev.estimate_gyro_bias(50, period=0.0, max_errors=10)
    assert est[0] == pytest.approx(0.01, abs=0.001)
    bus.inject_errors(12)
    with pytest.raises(OSError):
        dev.estimate_gyro_bias(50, period=0.0, max_errors=10)


def test_noise_variances_from_datasheet() -> None:
    acc, gyr = mpu.MPU6050Config(dlpf_cfg=3).noise_variances()
    assert acc == pytest.approx((400e-6 * 9.80665) ** 2 * 44.0)
    assert gyr == pytest.approx(math.radians(0.005) ** 2 * 42.0)


# -- orientation filter --------------------------------------------------------------------
def test_quaternion_helpers() -> None:
    q = quat_from_rotvec(np.array([0.0, 0.0, math.pi / 2]))
    assert quat_to_matrix(q) @ np.array([1.0, 0.0, 0.0]) == pytest.approx([0.0, 1.0, 0.0])
    a, b = np.array([0.2, -0.5, 0.8]), np.array([-1.0, 0.1, 0.3])
    r = quat_to_matrix(quat_from_two_vectors(a, b))
    assert r @ (a / np.linalg.norm(a)) == pytest.approx(b / np.linalg.norm(b))
    qq = quat_multiply(q, q)
    assert quat_to_matrix(qq) == pytest.approx(quat_to_matrix(quat_from_rotvec(np.array([0, 0, math.pi]))))
    assert quat_to_matrix(quat_from_two_vectors(a, -a)) @ a == pytest.approx(-a)


def _specific_force(q: np.ndarray, gravity: np.ndarray) -> np.ndarray:
    return quat_to_matrix(q).T @ (-gravity)


@pytest.mark.parametrize("gravity", [(0.0, 0.0, 9.81), (0.0, 0.0, -9.81)])
def test_filter_initial_alignment_hanging_and_upright(gravity: tuple[float, float, float]) -> None:
    g = np.array(gravity)
    f = ComplementaryFilter(gravity=g)
    q_true = quat_from_rotvec(np.array([0.4, -0.3, 0.0]))
    q = f.update(np.zeros(3), _specific_force(q_true, g), 0.005)
    assert tilt_error(q, q_true, down=g) < 1e-9
    f2 = ComplementaryFilter(gravity=g)
    assert tilt_error(f2.update(np.zeros(3), -g, 0.005), np.array([1.0, 0, 0, 0]), down=g) < 1e-9


def test_filter_converges_from_wrong_tilt() -> None:
    g = np.array([0.0, 0.0, 9.81])
    f = ComplementaryFilter(gravity=g, kp=2.0)
    f.reset(None)  # starts at identity
    q_true = quat_from_rotvec(np.array([0.6, 0.3, 0.0]))
    acc = _specific_force(q_true, g)
    errors = [tilt_error(f.update(np.zeros(3), acc, 0.005), q_true) for _ in range(800)]  # 4 s
    assert errors[0] > 0.6
    assert errors[200] < 0.5 * errors[0]  # ~1/kp time constant
    assert errors[-1] < 0.01


def test_filter_tracks_rotation_with_noise_and_bias() -> None:
    """Sway about x at 0.5 Hz with gyro noise and a residual bias: tilt error stays small."""
    rng = np.random.default_rng(0)
    g = np.array([0.0, 0.0, 9.81])
    f = ComplementaryFilter(gravity=g, kp=2.0, ki=0.2)
    dt, amp, wn = 0.005, 0.4, 2 * math.pi * 0.5
    worst = 0.0
    for k in range(2400):  # 12 s
        t = k * dt
        q_true = quat_from_rotvec(np.array([amp * math.sin(wn * t), 0.0, 0.0]))
        omega = np.array([amp * wn * math.cos(wn * t), 0.0, 0.0])
        gyro = omega + np.array([0.01, -0.01, 0.0]) + rng.normal(0, 0.003, 3)
        acc = _specific_force(q_true, g) + rng.normal(0, 0.05, 3)
        q = f.update(gyro, acc, dt)
        if t > 4.0:
            worst = max(worst, tilt_error(q, q_true))
    assert worst < 0.03  # rad
    assert f.bias[:2] == pytest.approx([0.01, -0.01], abs=0.004)


def test_filter_ignores_strong_acceleration() -> None:
    g = np.array([0.0, 0.0, 9.81])
    f = ComplementaryFilter(gravity=g, kp=5.0)
    f.reset(-g)
    for _ in range(100):
        q = f.update(np.zeros(3), np.array([15.0, 0.0, -9.81]), 0.005)  # |a| = 1.8 g: gated out
    assert tilt_error(q, np.array([1.0, 0, 0, 0])) < 1e-9


# -- pipeline (node logic without rclpy) ---------------------------------------------------
def test_pipeline_states_and_retry() -> None:
    bus, dev = make(gyro_bias=(0.02, 0.0, 0.0))
    pipe = mpu.ImuPipeline(dev, ComplementaryFilter(), bias_samples=10, max_retries=3, reinit_after=5)
    assert pipe.step(0.0) is None and pipe.health.state == "bias"
    for k in range(10):
        assert pipe.step(0.005 * (k + 1)) is None
    assert pipe.health.state == "run"
    assert dev.gyro_bias[0] == pytest.approx(0.02, abs=0.001)
    bus.inject_errors(3)  # within the retries: the sample still comes out
    out = pipe.step(0.06)
    assert out is not None and pipe.health.bus_errors == 3 and pipe.health.level() == 1
    assert out.sample.gyro == pytest.approx([0.0, 0.0, 0.0], abs=0.001)
    pipe.health.new_period()
    assert pipe.health.level() == 0


def test_pipeline_reinitializes_after_persistent_errors() -> None:
    bus, dev = make()
    pipe = mpu.ImuPipeline(dev, ComplementaryFilter(), bias_samples=0, max_retries=1, reinit_after=3)
    pipe.step(0.0)
    assert pipe.health.state == "run" and pipe.step(0.005) is not None
    bus.inject_errors(6)  # 3 steps x 2 attempts
    for k in range(3):
        assert pipe.step(0.01 + 0.005 * k) is None
        if k < 2:
            assert pipe.health.level() == 2
    assert pipe.health.state == "init" and pipe.health.reinitializations == 1
    bus.device.reset()  # e.g. a brown-out put the chip back to sleep
    pipe.step(0.03)
    assert pipe.health.state == "run"
    assert pipe.step(0.035) is not None


def test_pipeline_init_retries_until_device_answers() -> None:
    bus, dev = make()
    del bus.devices[0x68]  # unplugged
    pipe = mpu.ImuPipeline(dev, ComplementaryFilter(), bias_samples=0)
    for k in range(5):
        assert pipe.step(0.005 * k) is None
    assert pipe.health.state == "init" and pipe.health.bus_errors == 5 and pipe.health.level() == 2
    bus.attach(0x68, bus.device)
    pipe.step(0.03)
    assert pipe.step(0.035) is not None


# -- VQF adapter (the node's default filter) -----------------------------------------------
@pytest.mark.parametrize("gravity", [(0.0, 0.0, 9.81), (0.0, 0.0, -9.81)])
def test_vqf_reports_a_static_tilt_in_soft_base(gravity: tuple[float, float, float]) -> None:
    """A sensor held at a known tilt, hanging or upright: VQF's output is that tilt in soft_base."""
    from soft_drivers.core.orientation import VqfFilter

    g = np.array(gravity)
    q_true = quat_from_rotvec(np.array([0.4, -0.3, 0.0]))
    f = VqfFilter(gravity=g, sample_period=0.005)
    c = ComplementaryFilter(gravity=g)
    for _ in range(600):  # 3 s
        q = f.update(np.zeros(3), _specific_force(q_true, g), 0.005)
        qc = c.update(np.zeros(3), _specific_force(q_true, g), 0.005)
    assert tilt_error(q, q_true, down=g) < 0.005
    # same heading convention as the complementary filter (no yaw at start): the same quaternion
    assert min(np.abs(q - qc).max(), np.abs(q + qc).max()) < 0.005


def test_vqf_tracks_rotation_with_noise_and_bias_like_the_complementary_filter() -> None:
    """The sway of test_filter_tracks_rotation_with_noise_and_bias: VQF with the node's tauAcc (1 s) meets
    the same bound (with VQF's default 3 s the tilt lags the uncompensated bias: worst 0.038 rad)."""
    from soft_drivers.core.orientation import VqfFilter

    rng = np.random.default_rng(0)
    g = np.array([0.0, 0.0, 9.81])
    f = VqfFilter(gravity=g, sample_period=0.005, tau_acc=1.0)
    dt, amp, wn = 0.005, 0.4, 2 * math.pi * 0.5
    worst = 0.0
    for k in range(2400):  # 12 s
        t = k * dt
        q_true = quat_from_rotvec(np.array([amp * math.sin(wn * t), 0.0, 0.0]))
        omega = np.array([amp * wn * math.cos(wn * t), 0.0, 0.0])
        gyro = omega + np.array([0.01, -0.01, 0.0]) + rng.normal(0, 0.003, 3)
        acc = _specific_force(q_true, g) + rng.normal(0, 0.05, 3)
        q = f.update(gyro, acc, dt)
        if t > 4.0:
            worst = max(worst, tilt_error(q, q_true))
    assert worst < 0.03  # rad
