mvio_add_module(vision SOURCES camera.cc triangulation.cc DEPS mvio::geometry)
