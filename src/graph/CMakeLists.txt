mvio_add_module(graph SOURCES key.cc noise_model.cc values.cc factor.cc factor_graph.cc batch_solver.cc
                DEPS mvio::core)
