mvio_add_module(factors SOURCES imu_factor.cc DEPS mvio::imu mvio::graph)
