add_executable(mvio main.cc cmd_preintegrate.cc cmd_run.cc cmd_experiment.cc cmd_simulate.cc cmd_eval.cc cmd_sequences.cc progress.cc run_output.cc)
target_link_libraries(mvio PRIVATE mvio::eval mvio::experiments mvio::pipeline mvio::factors mvio::io mvio::sim CLI11::CLI11
                                   nlohmann_json::nlohmann_json)
mvio_set_warnings(mvio)
