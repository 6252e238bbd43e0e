find_package(benchmark REQUIRED)
add_executable(mvio_bench mvio_bench.cc)
target_link_libraries(mvio_bench PRIVATE mvio::factors mvio::sim benchmark::benchmark)
mvio_set_warnings(mvio_bench)
