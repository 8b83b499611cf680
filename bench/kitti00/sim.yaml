# The KITTI odometry 00 route (4541 scans, 3.7 km, 470 s) for bench/kitti00/run.sh:
#   fusemap sim --config sim.yaml --trajectory .../poses/00.txt --format kitti-poses
# Every key not given here keeps the simulator's default (sim/README.md). The lidar is thinned to
# 32 beams at 0.8 deg azimuth (14.4k rays per sweep, about an eighth of an HDL-64E) so that the
# drive simulates and maps in minutes; IMU, GNSS and wheel keep their defaults.
seed: 1
lidar:
  beams: 32
  azimuth_res_deg: 0.8
