mvio_add_module(imu SOURCES imu_params.cc preintegration.cc euler_preintegration.cc
                DEPS mvio::geometry)
