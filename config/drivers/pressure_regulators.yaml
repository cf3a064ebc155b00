# Parameters of the pressure_regulators node (soft_drivers). All are read once at start.
# Use: pressure_regulators --ros-args --params-file config/drivers/pressure_regulators.yaml
pressure_regulators:
  ros__parameters:
    backend: "fake"               # i2c | serial | fake
    n_channels: 3                 # regulators = bellows, in bellow order
    rate: 125.0                   # Hz, read + publish /bellow<k>/pressure (contract: >= 100)
    rt_priority: 40               # SCHED_FIFO priority of the executor thread (0: normal); needs
                                  # CAP_SYS_NICE or an rtprio limit, else a warning and normal priority
    command_timeout: 0.2          # s without a valid /pressure/command -> vent all channels to 0 Pa
    pressure_min: -100000.0       # Pa, set-points below are clamped (throttled warning)
    pressure_max: 100000.0        # Pa, set-points above are clamped
    pressure_variance: 250000.0   # Pa^2, FluidPressure.variance (VEAB accuracy ~ +-0.5 kPa)
    calibration_file: "config/drivers/regulators.yaml"   # empty: built-in defaults (same values)
    # i2c backend
    i2c_bus: 1                    # /dev/i2c-1
    dac_addresses: [96]           # MCP4728 at 0x60 (channels 1-4); add 97 (0x61) for channels 5-8
    adc_addresses: [72]           # ADS1115 at 0x48 (ADDR to GND); 73 (0x49, ADDR to VDD) for 5-8
    adc_fsr_v: 4.096              # PGA full scale [V]: 6.144 4.096 2.048 1.024 0.512 0.256
    adc_data_rate: 860            # samples/s: 8 16 32 64 128 250 475 860
    adc_mode: "single_shot"       # single_shot | continuous
    # serial backend
    serial_port: "/dev/ttyACM0"
    serial_baud: 115200
    serial_timeout: 0.05          # s per reply
    serial_checksum: false
    # fake backend (emulated MCP4728 + ADS1115 or serial bridge, first-order regulators)
    fake_transport: "i2c"         # i2c | serial
    fake_time_constant: 0.05      # s
    fake_noise_pa: 0.0            # Pa std on the regulator output
    fake_state_file: ""           # JSON file with the emulated set-points (tests)
    fake_error_rate: 0.0          # probability of an I2C error per transaction
    fake_seed: 0
    fake_plugin: ""               # e.g. soft_drivers.ros.hil:regulators_truth
