odometry: {? [a, b] : 1}
