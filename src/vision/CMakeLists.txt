mvio_add_module(vision SOURCES camera.cc DEPS mvio::geometry)
