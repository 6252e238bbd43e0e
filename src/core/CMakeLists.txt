mvio_add_module(core SOURCES error.cc DEPS Eigen3::Eigen fmt::fmt)
