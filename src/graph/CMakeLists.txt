mvio_add_module(graph SOURCES key.cc noise_model.cc values.cc factor.cc factor_graph.cc batch_solver.cc
                isam2.cc robust_loss.cc
                DEPS mvio::core PRIVATE_DEPS ${CCOLAMD_LIBRARY})
target_include_directories(mvio_graph PRIVATE ${SUITESPARSE_INCLUDE_DIR})
