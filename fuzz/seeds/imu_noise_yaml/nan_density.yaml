noise:
  acc_white: .nan
  gyro_white: 1
  acc_bias_rw: 1
  gyro_bias_rw: 1
