# fusemap run on the simulated KITTI 00 route: lidar odometry and loop closures only (no IMU,
# no wheel speeds, no GNSS), the reference for what the IMU adds.
factors:
  gnss: false
  imu: false
  wheel: false
# One solve every 25 key frames (default 10): 64 instead of 158 solves of the whole graph; with
# the IMU the back end takes 38 s instead of 51 s, at the same APE and loops.
backend:
  optimize_every: 25
