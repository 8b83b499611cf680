imu
