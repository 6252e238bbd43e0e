mvio_add_module(factors SOURCES imu_factor.cc structureless_vision_factor.cc
                DEPS mvio::imu mvio::vision mvio::graph)
