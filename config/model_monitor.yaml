# Parameters of the `model_monitor` node (soft_model): the model run beside the robot.
# Use: model_monitor --ros-args --params-file config/model_monitor.yaml
model_monitor:
  ros__parameters:
    model_file: "config/plant_model.yaml"   # the model to watch (e.g. the output of soft-identify)
    rate_hz: 100.0                # Hz, integration + publish rate of /model/*
    substeps: 2                   # trapezoid steps per period
    reanchor_interval: 5.0        # s, reset to the latest /joint_states this often (0: only at start)
    error_window: 10.0            # s, window of /model/nrmse
    joint_states_topic: "joint_states"
    spatial_steps: 30
