mvio_add_module(experiments SOURCES bias_correction.cc DEPS mvio::sim mvio::imu)
