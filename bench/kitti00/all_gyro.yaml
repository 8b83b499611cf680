# all.yaml with the gyro's rotation for the front end's prediction and deskew instead of the
# constant-velocity motion model (odometry.use_imu_rotation): the diagnostic run of the lidar
# factors' heavy tail (README, "The KITTI 00 route, simulated"; bench/kitti00/lidar_tail.py).
#   fusemap run DRIVE --out OUT --config bench/kitti00/all_gyro.yaml
factors:
  gnss: true
  wheel: true
backend:
  optimize_every: 25
odometry:
  use_imu_rotation: true
