# fusemap run on the simulated KITTI 00 route with every factor type: lidar, IMU, loops, wheel
# speeds and GNSS. The GNSS fixes are the simulated receiver's (gnss.source auto picks the log's
# own fixes): at most 1 Hz, 1 m horizontal / 2 m vertical sigma (sim.yaml).
factors:
  gnss: true
  wheel: true
# One solve every 25 key frames (default 10): 64 instead of 158 solves of the whole graph; with
# the IMU the back end takes 38 s instead of 51 s, at the same APE and loops.
backend:
  optimize_every: 25
