# fusemap run on the simulated KITTI 00 route with every factor type: lidar, IMU, loops, wheel
# speeds and GNSS (the default degradation: at most 1 Hz, 1 m horizontal / 2 m vertical sigma).
factors:
  gnss: true
  wheel: true
