mvio_add_module(sim SOURCES trajectory.cc imu_simulator.cc vio_scenario.cc renderer.cc
                DEPS mvio::imu mvio::vision)
