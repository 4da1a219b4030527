rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    dockfit.b_c: '2.98'
    dockfit.d_dc: '0.0103'
    dockfit.k_cp: '130.0'
    dockfit.m_c: '23.0'
    dockfit.m_pt: '0.003'
    dockfit.m_t: '15.1'
    dockfit.p: '0.00081'
    dockfit.p_eq13: '0.002'
    dockfit.t_d: '1.5'
  duration:
    nanoseconds: 11001349385
  files:
  - duration:
      nanoseconds: 11001349385
    message_count: 21379
    path: A3_passive_bag.mcap
    starting_time:
      nanoseconds_since_epoch: 1796083199999999552
  message_count: 21379
  relative_file_paths:
  - A3_passive_bag.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1796083199999999552
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 5170
    topic_metadata:
      name: /phasespace/chaser/pose
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: 
        RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
  - message_count: 5208
    topic_metadata:
      name: /phasespace/target/pose
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: 
        RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
  - message_count: 11000
    topic_metadata:
      name: /ft_sensor/wrench
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/WrenchStamped
      type_description_hash: 
        RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77
  - message_count: 1
    topic_metadata:
      name: /tf_static
      offered_qos_profiles: []
      serialization_format: cdr
      type: tf2_msgs/msg/TFMessage
      type_description_hash: 
        RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087
  version: 9
