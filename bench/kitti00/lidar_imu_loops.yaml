# fusemap run on the simulated KITTI 00 route: lidar odometry, IMU pre-integration and loop
# closures; no GNSS, no wheel speeds. Keys not given keep their defaults (docs/config.md).
factors:
  gnss: false
  wheel: false
