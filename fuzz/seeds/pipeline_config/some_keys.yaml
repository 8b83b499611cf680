input:
  max_scans: 10
  topic_imu: /imu
odometry:
  deskew: true
  min_range_m: 1.0
  max_range_m: 80
extrinsics:
  t_b_l: [0.1, 0, 1.2]
factors:
  gnss: false
map:
  tile_size_m: 50
  overview_voxel_m: 0.5
