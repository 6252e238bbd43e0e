mvio_add_module(eval SOURCES trajectory_eval.cc DEPS mvio::io nlohmann_json::nlohmann_json)
