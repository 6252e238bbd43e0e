mvio_add_module(pipeline SOURCES estimator.cc sim_runner.cc DEPS mvio::factors mvio::graph mvio::sim)
