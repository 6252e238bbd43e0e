mvio_add_module(io SOURCES csv.cc euroc.cc euroc_writer.cc output.cc image_io.cc trajectory_io.cc dataset.cc yaml_file.cc html_report.cc DEPS mvio::imu mvio::vision
                PRIVATE_DEPS yaml-cpp mvio::opencv)
