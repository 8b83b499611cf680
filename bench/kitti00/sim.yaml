# The KITTI odometry 00 route (4541 poses, 3.7 km, 470 s) for bench/kitti00/run.sh:
#   fusemap sim --config sim.yaml --trajectory .../poses/00.txt --format kitti-poses
# Every key not given here keeps the simulator's default (sim/README.md). The lidar is thinned to
# 32 beams at 0.8 deg azimuth (14.4k rays per sweep, an eighth of an HDL-64E at 0.2 deg) so that
# the drive simulates and maps in minutes. The GNSS receiver has the figures fusemap run uses when
# it degrades ground truth (1 Hz, 1 m horizontal, 2 m vertical); IMU and wheel keep the defaults.
# The heading follows the path (trajectory.heading_from_motion, sim/README.md): the poses' own
# heading is 1.9 deg rms off their direction of travel, a sideways slip no car and no encoder
# model has.
seed: 1
gnss:
  rate_hz: 1.0
  sigma_h_m: 1.0
  sigma_v_m: 2.0
lidar:
  beams: 32
  azimuth_res_deg: 0.8
trajectory:
  heading_from_motion: true
