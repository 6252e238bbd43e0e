mvio_add_module(sim SOURCES trajectory.cc imu_simulator.cc DEPS mvio::imu)
