lidar: {[1]: 2}
