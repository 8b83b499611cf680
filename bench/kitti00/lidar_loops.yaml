# fusemap run on the simulated KITTI 00 route: lidar odometry and loop closures only (no IMU,
# no wheel speeds, no GNSS), the reference for what the IMU adds.
factors:
  gnss: false
  imu: false
  wheel: false
