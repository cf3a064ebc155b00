# Parameters of the imu node (soft_drivers). All are read once at start.
# Use: imu --ros-args --params-file config/drivers/imu.yaml
imu:
  ros__parameters:
    backend: "fake"               # i2c | fake
    i2c_bus: 1
    address: 104                  # 0x68 (AD0 low); 105 = 0x69
    rate: 200.0                   # Hz, SMPLRT_DIV = 1000 / rate - 1 (DLPF on)
    rt_priority: 40               # SCHED_FIFO priority of the executor thread (0: normal); needs
                                  # CAP_SYS_NICE or an rtprio limit, else a warning and normal priority
    accel_range_g: 4              # 2 | 4 | 8 | 16
    gyro_range_dps: 500           # 250 | 500 | 1000 | 2000
    dlpf_cfg: 3                   # 0..6; 3 = 44 Hz accel / 42 Hz gyro bandwidth
    bias_samples: 100             # gyro samples averaged at start (robot at rest)
    gravity: [0.0, 0.0, 9.81]     # m/s^2 in soft_base (robot hanging down: +z)
    filter: "vqf"                 # vqf (maintained VQF, benchmarks/bench_orientation.py) | complementary
    filter_tau_acc: 1.0           # s, vqf: accelerometer time constant
    filter_kp: 2.0                # 1/s, complementary filter tilt gain
    filter_ki: 0.0                # 1/s^2, residual gyro bias estimation
    frame_id: "soft_tip"          # tip frame (IMU mounted at the tip, axes aligned with it)
    orientation_stddev_tilt: 0.02 # rad
    orientation_stddev_yaw: 0.2   # rad (yaw is gyro-integrated only)
    max_retries: 3                # immediate retries of a failed burst read
    reinit_after: 20              # failed periods before re-initialising the chip
    diagnostics_period: 1.0       # s
    # fake backend
    fake_error_rate: 0.0
    fake_gyro_bias: [0.0, 0.0, 0.0]
    fake_gyro_noise: 0.002        # rad/s std per sample
    fake_accel_noise: 0.02        # m/s^2 std per sample
    fake_orientation: [1.0, 0.0, 0.0, 0.0]   # w x y z of soft_tip in soft_base
    fake_seed: 0
    fake_plugin: ""               # e.g. soft_drivers.ros.hil:imu_from_topic
