# all.yaml with each scan deskewed again after its registration with the rate of the step just
# registered, and the registration refined from there (odometry.deskew_iterations), without the
# IMU: whether the constant-velocity deskew's ringing goes when the deskew uses the scan's own
# motion (README, "The KITTI 00 route, simulated").
#   fusemap run DRIVE --out OUT --config bench/kitti00/all_redeskew.yaml
factors:
  gnss: true
  wheel: true
backend:
  optimize_every: 25
odometry:
  deskew_iterations: 1
