# Simulated graph: the plant stands in for the regulators and the IMU; estimator and controller
# are the same nodes as in graph_hw.yaml. Run: soft-bringup config/graph_sim.yaml
# (paths are relative to this file; run from the repository root so that model_file resolves).
# The only difference to graph_hw.yaml is the "hardware" block: which nodes publish
# /bellow<k>/pressure and /imu/*.
env:
  RCUTILS_CONSOLE_OUTPUT_FORMAT: "[{severity}] [{time}] {message}"
nodes:
  # --- hardware (simulated) -------------------------------------------------------------------
  - package: soft_model
    executable: plant
    name: plant
    params_file: plant.yaml
    parameters:                    # the simulated RealSense of soft_perception renders the tip marker
      sensors: ["soft_perception.ros.camera_sim:RgbdCameraSensor"]
  # --- the rest of the graph (identical in graph_hw.yaml) -------------------------------------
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
