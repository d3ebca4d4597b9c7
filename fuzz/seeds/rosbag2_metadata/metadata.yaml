rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  message_count: 4
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - run_0.mcap
  - run_1.mcap
  ros_distro: jazzy
