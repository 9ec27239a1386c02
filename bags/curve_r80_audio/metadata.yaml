rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration: &id003
    nanoseconds: 23840000000
  starting_time:
    nanoseconds_since_epoch: 1780300800002000000
  message_count: 6364
  topics_with_message_count:
  - topic_metadata:
      name: /angle_of_attack
      type: std_msgs/msg/Float64
      serialization_format: cdr
      offered_qos_profiles: &id002
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline: &id001
          sec: 9223372036
          nsec: 854775807
        lifespan: *id001
        liveliness: automatic
        liveliness_lease_duration: *id001
        avoid_ros_namespace_conventions: false
      type_description_hash: ''
    message_count: 2285
  - topic_metadata:
      name: /wheel_load
      type: geometry_msgs/msg/WrenchStamped
      serialization_format: cdr
      offered_qos_profiles: *id002
      type_description_hash: ''
    message_count: 2385
  - topic_metadata:
      name: /odom
      type: nav_msgs/msg/Odometry
      serialization_format: cdr
      offered_qos_profiles: *id002
      type_description_hash: ''
    message_count: 1193
  - topic_metadata:
      name: /observed_squeal
      type: std_msgs/msg/Bool
      serialization_format: cdr
      offered_qos_profiles: *id002
      type_description_hash: ''
    message_count: 239
  - topic_metadata:
      name: /gps
      type: sensor_msgs/msg/NavSatFix
      serialization_format: cdr
      offered_qos_profiles: *id002
      type_description_hash: ''
    message_count: 24
  - topic_metadata:
      name: /audio
      type: std_msgs/msg/Int16MultiArray
      serialization_format: cdr
      offered_qos_profiles: *id002
      type_description_hash: ''
    message_count: 238
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - curve_r80_audio_0.mcap
  files:
  - path: curve_r80_audio_0.mcap
    starting_time:
      nanoseconds_since_epoch: 1780300800002000000
    duration: *id003
    message_count: 6364
  custom_data: {}
  ros_distro: jazzy
