# Hardware graph: the drivers publish /bellow<k>/pressure and /imu/*; estimator and controller
# are the same nodes as in graph_sim.yaml. Run: soft-bringup config/graph_hw.yaml
#
# By default the drivers use their fake backends (emulated MCP4728/ADS1115 and MPU-6050), and a
# `plant` in hardware-in-the-loop mode supplies their physics: it applies the emulated regulators'
# output pressures (/pressure_regulators/sim_pressures) and feeds the fake IMU through /sim/imu;
# it publishes none of the driver topics, only the simulated camera (as realsense2_camera would).
# On the real robot: set backend: "i2c" (or "serial")
# in config/drivers/*.yaml, drop the fake_plugin parameters, replace the `plant` node by
# realsense2_camera (topics /camera/camera/...).
env:
  RCUTILS_CONSOLE_OUTPUT_FORMAT: "[{severity}] [{time}] {message}"
nodes:
  # --- hardware -------------------------------------------------------------------------------
  - package: soft_drivers
    executable: pressure_regulators
    name: pressure_regulators
    params_file: drivers/pressure_regulators.yaml
    parameters: {fake_plugin: "soft_drivers.ros.hil:regulators_truth"}
  - package: soft_drivers
    executable: imu
    name: imu
    params_file: drivers/imu.yaml
    parameters: {fake_plugin: "soft_drivers.ros.hil:imu_from_topic"}
    ros_args: ["-r", "~/sim_imu:=/sim/imu"]
  - package: soft_model            # physics of the fake hardware only (remove on the real robot)
    executable: plant
    name: plant
    params_file: plant.yaml
    parameters:
      input_topic: "/pressure_regulators/sim_pressures"
      publish_hardware_topics: false
      sensors: ["soft_perception.ros.camera_sim:RgbdCameraSensor"]   # stands in for realsense2_camera
  # --- the rest of the graph (identical in graph_sim.yaml) ------------------------------------
  - package: soft_perception
    executable: estimator
    name: estimator
    params_file: estimator.yaml
  - package: soft_control
    executable: pbac
    name: pbac
    params_file: pbac.yaml
  - package: soft_model
    executable: model_monitor
    name: model_monitor
    params_file: model_monitor.yaml
  - package: soft_model            # /tf (link tips) and /tf_static (soft_tip, bellows) from joint_states
    executable: state_publisher
    name: state_publisher
