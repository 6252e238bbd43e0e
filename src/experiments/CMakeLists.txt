find_package(Threads REQUIRED)
mvio_add_module(experiments SOURCES bias_correction.cc monte_carlo.cc euler_comparison.cc faults.cc
                replay.cc
                DEPS mvio::pipeline mvio::sim mvio::imu mvio::io mvio::eval Threads::Threads)
