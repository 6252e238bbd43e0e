mvio_add_module(io SOURCES csv.cc euroc.cc output.cc DEPS mvio::imu PRIVATE_DEPS yaml-cpp)
