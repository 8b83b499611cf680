imu:
  noise:
    acc_white: 0.002
    gyro_white: 1.7e-4
    acc_bias_rw: 3e-3
    gyro_bias_rw: 2e-5
