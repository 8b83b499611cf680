# all.yaml with the gyro's rotation for the front end's deskew only, the prediction staying the
# constant-velocity model (odometry.use_imu_for_deskew): which of the two the lidar factors' tail
# comes from (README, "The KITTI 00 route, simulated"; all_gyro.yaml changes both).
#   fusemap run DRIVE --out OUT --config bench/kitti00/all_deskew.yaml
factors:
  gnss: true
  wheel: true
backend:
  optimize_every: 25
odometry:
  use_imu_for_deskew: true
