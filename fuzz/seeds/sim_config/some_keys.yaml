seed: 3
date: "2030_01_02"
lidar:
  beams: 16
gnss:
  rate_hz: 2
