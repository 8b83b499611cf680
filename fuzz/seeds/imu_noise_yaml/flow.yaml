noise: {accelerometer_noise_density: 0.01, gyroscope_noise_density: 0.001, accelerometer_random_walk: 0.001, gyroscope_random_walk: 1e-5}
