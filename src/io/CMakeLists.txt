mvio_add_module(io SOURCES csv.cc euroc.cc euroc_writer.cc output.cc DEPS mvio::imu
                PRIVATE_DEPS yaml-cpp)
