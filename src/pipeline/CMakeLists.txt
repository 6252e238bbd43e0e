mvio_add_module(pipeline SOURCES estimator.cc sim_runner.cc config.cc initialization.cc vio_pipeline.cc
                DEPS mvio::factors mvio::graph mvio::sim mvio::io mvio::frontend PRIVATE_DEPS yaml-cpp)
