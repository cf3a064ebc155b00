# Parameters of the soft_perception estimator node (executable `estimator`) and of `soft-estimate --params`.
# Units in brackets; see docs/perception.md. `estimator --help` lists every parameter with its range.
estimator:
  ros__parameters:
    # inputs (realsense2_camera 4.x names: node /camera/camera), node-relative: a namespace moves them
    color_topic: camera/camera/color/image_raw
    depth_topic: camera/camera/aligned_depth_to_color/image_raw
    camera_info_topic: camera/camera/color/camera_info
    imu_topic: imu/data
    # sensors used and when they count as missing
    use_camera: true
    use_imu: true
    use_pressure: true
    camera_timeout: 0.5          # [s]
    imu_timeout: 0.1             # [s]
    pressure_timeout: 0.1        # [s]
    # filter
    rate_hz: 100.0               # [Hz] filter steps / joint_states between frames
    time_constant_elongation: 0.1  # [s] complementary filter (low-pass q_dyn, high-pass q_qs)
    time_constant_curvature: 0.02  # [s]
    time_constant_no_pressure: 0.0 # [s] without pressures (0: q = q_dyn)
    qs_time_constant: 1.0        # [s] relax to q_qs when camera and IMU are missing
    velocity_time_constant: 0.03 # [s]
    position_std: 0.0005         # [m] tip marker
    tilt_std: 0.01               # [rad] IMU tip axis
    # tip marker (green sphere)
    marker_radius: 0.010         # [m]
    marker_offset: 0.012         # [m] centre beyond the tip along the tip z axis
    marker_hue_min: 45           # OpenCV hue 0..180
    marker_hue_max: 85
    # ArUco markers on the base plate (plane z = 0 of soft_base)
    aruco_dictionary: DICT_4X4_50
    aruco_ids: [0, 1, 2, 3]
    aruco_centers: [0.07, 0.07, -0.07, 0.07, -0.07, -0.07, 0.07, -0.07]   # [m] x1, y1, x2, y2, ...
    aruco_marker_size: 0.03      # [m]
    aruco_every: 15              # [frames] once converged
    aruco_min_frames: 30         # [frames] averaged
    aruco_use_depth: true
    # quasi-static estimate q_qs from the pressures: linear | model | none
    quasi_static: linear
    model_file: ""               # for quasi_static: model
    k_e: [13.0]                  # [J] per link (one value: all links)
    k_b: [0.06]                  # [N m/rad]
    a_eps: [6.2e-6]              # [m^3]  (empty list: geometric L * bellow_area)
    a_kappa: [7.9e-8]            # [m^4]
    diagnostics_rate_hz: 1.0     # [Hz]
