mvio_add_module(graph SOURCES key.cc noise_model.cc values.cc factor.cc DEPS mvio::core)
