# Parameters of the `pbac` node (soft_control): passivity-based adaptive controller, seed eq. 3.53-3.55.
# Units: q = (eps [-], kappa_x [1/m], kappa_y [1/m]) per link; gains per joint of a link (repeated per link)
# or one value per joint. See docs/control.md.
# These defaults are the robust set for the ROS graph (sampled at 250 Hz over DDS, delays, noise, a light
# and stiff elongation): desired compensation, low elongation gains, slow adaptation. The seed's gains
# (Example 3.7) are used by soft-pbac-sim.
pbac:
  ros__parameters:
    law: pbac                      # pbac | pd_gravity | computed_torque
    rate_hz: 250.0                 # controller timer [Hz]
    rt_priority: 0                 # SCHED_FIFO priority of the controller process (0: normal; needs rights)
    model_file: ""                 # model file YAML (robot + effects); "" -> /robot_description + baseline guesses
    adapt: [stiffness, payload]    # groups (stiffness, payload, damping, asymmetry) or full names effect.param[i]
    Lambda: [3.0, 3.0, 3.0]        # [1/s]   (seed Example 3.7: 1)
    kp: [0.5, 5.0e-5, 5.0e-5]      # [J, N m^3, N m^3]  (seed Example 3.7: 5 on eps)
    kd: [0.0, 1.0e-5, 1.0e-5]      # [J s, N m^3 s, N m^3 s] (seed: 1.0 on eps; see docs/control.md)
    kpi: [-1.0]                    # per estimated parameter; [-1] -> kpi_relative * theta0^2
    kpi_relative: 10.0             # [1/W]   (Example 3.7 simulation: ~300)
    ct_omega: 10.0                 # computed torque [rad/s]
    ct_zeta: 1.0
    u_min: -60000.0                # [Pa] gauge
    u_max: 100000.0                # [Pa] gauge (the plant and the regulators clamp at 100 kPa)
    compensation: desired          # state (seed eq. 3.54) | desired (model terms along the reference)
    composite_gain: 0.0            # [J/(Pa^2 s^2)] concurrent-learning term (0: seed's gradient law; Example 3.7 sim: 1e-6)
    composite_size: 40             # history-stack slots
    composite_window: 12           # control periods per stack point (48 ms at 250 Hz: averages velocity noise)
    freeze_when_saturated: true    # anti-windup
    state_timeout: 0.1             # [s] -> zero pressure, latched fault
    velocity_cutoff_hz: 20.0       # when /joint_states has no velocity
    reference: setpoint            # setpoint | circle_3_61 | tip_circle | topic
    reference_type: trajectory     # /reference is trajectory_msgs/JointTrajectory (or joint_state)
    setpoint: [0.01, 10.0, 0.0]    # per link [-, 1/m, 1/m]
    eps0: 0.01                     # eq. 3.61
    eps_amp: 0.01
    kappa_amp: 30.0                # [1/m]
    omega: 1.0                     # [rad/s]
    tip_center: [0.0, 0.0, 0.06]   # [m] in soft_base
    tip_radius: 0.01               # [m]
    ramp_time: 2.0                 # [s] blend from the measured state
    monitor_every: 5               # ticks between /pbac/parameters, /pbac/error, /pbac/status
    reset: false                   # set true at run time to clear a latched fault
