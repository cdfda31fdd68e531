rosbag2_bagfile_information:
  version: 5
  storage_identifier: sqlite3
  duration:
    nanoseconds: 100999999
  starting_time:
    nanoseconds_since_epoch: 1765000000000000000
  message_count: 22
  topics_with_message_count:
  - topic_metadata:
      name: /camera/camera/aligned_depth_to_color/camera_info
      type: sensor_msgs/msg/CameraInfo
      serialization_format: cdr
      offered_qos_profiles: ''
    message_count: 3
  - topic_metadata:
      name: /camera/camera/aligned_depth_to_color/image_raw/compressedDepth
      type: sensor_msgs/msg/CompressedImage
      serialization_format: cdr
      offered_qos_profiles: ''
    message_count: 3
  - topic_metadata:
      name: /camera/camera/color/camera_info
      type: sensor_msgs/msg/CameraInfo
      serialization_format: cdr
      offered_qos_profiles: ''
    message_count: 3
  - topic_metadata:
      name: /camera/camera/color/image_raw/compressed
      type: sensor_msgs/msg/CompressedImage
      serialization_format: cdr
      offered_qos_profiles: ''
    message_count: 3
  - topic_metadata:
      name: /detections
      type: vision_msgs/msg/Detection3DArray
      serialization_format: cdr
      offered_qos_profiles: ''
    message_count: 3
  - topic_metadata:
      name: /tf
      type: tf2_msgs/msg/TFMessage
      serialization_format: cdr
      offered_qos_profiles: ''
    message_count: 6
  - topic_metadata:
      name: /tf_static
      type: tf2_msgs/msg/TFMessage
      serialization_format: cdr
      offered_qos_profiles: ''
    message_count: 1
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - bag_0.db3
