# fusemap run on the simulated KITTI 00 route: lidar odometry, IMU pre-integration and loop
# closures; no GNSS, no wheel speeds. Keys not given keep their defaults (docs/config.md).
factors:
  gnss: false
  wheel: false
# One solve every 25 key frames (default 10): 64 instead of 158 solves of the whole graph; with
# the IMU the back end takes 38 s instead of 51 s, at the same APE and loops.
backend:
  optimize_every: 25
