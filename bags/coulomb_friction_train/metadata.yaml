rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    hidden_effect: coulomb_friction
    note: 'SIMULATED data (soft-make-bags), not a recording. Hidden effect: coulomb_friction
      (dry friction with pre-sliding (mu 0.04 J, 2.5e-4 N m^2; slip 1.5e-3, 0.2 1/m)).
      Programme: train. True model effects: {"gravity": {}, "linear_elasticity": {"k_e":
      [15.0], "k_b": [0.05]}, "rayleigh_damping": {"r_eps": [0.003], "r_kappa": [3e-07]},
      "pneumatic_actuation": {"a_eps": [6.5e-06], "a_kappa": [8e-08]}, "coulomb_friction":
      {"mu": [[0.04, 0.00025, 0.00025]], "slip": [[0.0015, 0.2, 0.2]]}}'
    simulated: 'true'
  duration:
    nanoseconds: 29990000000
  files:
  - duration:
      nanoseconds: 29990000000
    message_count: 15901
    path: coulomb_friction_train.mcap
    starting_time:
      nanoseconds_since_epoch: 1700000000000000000
  message_count: 15901
  relative_file_paths:
  - coulomb_friction_train.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1700000000000000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 1
    topic_metadata:
      name: /robot_description
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 1
        durability: transient_local
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/String
      type_description_hash: 
        RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18
  - message_count: 3000
    topic_metadata:
      name: /bellow1/pressure
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/FluidPressure
      type_description_hash: 
        RIHS01_22dfb2b145a0bd5a31a1ac3882a1b32148b51d9b2f3bab250290d66f3595bc32
  - message_count: 3000
    topic_metadata:
      name: /bellow2/pressure
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/FluidPressure
      type_description_hash: 
        RIHS01_22dfb2b145a0bd5a31a1ac3882a1b32148b51d9b2f3bab250290d66f3595bc32
  - message_count: 3000
    topic_metadata:
      name: /bellow3/pressure
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/FluidPressure
      type_description_hash: 
        RIHS01_22dfb2b145a0bd5a31a1ac3882a1b32148b51d9b2f3bab250290d66f3595bc32
  - message_count: 3000
    topic_metadata:
      name: /joint_states
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  - message_count: 3000
    topic_metadata:
      name: /sim/joint_states
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  - message_count: 900
    topic_metadata:
      name: /tip/position
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PointStamped
      type_description_hash: 
        RIHS01_4c0296af86e01e562e9e0405d138a01537247580076c58ea38d7923ac1045897
  version: 9
