mvio_add_module(geometry SOURCES so3.cc DEPS mvio::core)
