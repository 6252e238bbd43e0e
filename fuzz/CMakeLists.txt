# libFuzzer targets, one per reader of outside input (scripts/fuzz.sh configures, builds and
# runs them). Each links the module it fuzzes; the libraries get the coverage instrumentation
# from MVIO_SANITIZE=fuzzer-no-link,address,undefined (scripts/fuzz.sh sets it), and the
# targets add libFuzzer itself (its main) here.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "MVIO_FUZZ needs clang and libFuzzer: configure with CXX=clang++ "
                      "(scripts/fuzz.sh does)")
endif()

function(mvio_add_fuzzer name)
  cmake_parse_arguments(F "" "" "DEPS" ${ARGN})
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE ${F_DEPS})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  mvio_set_warnings(${name})
endfunction()

mvio_add_fuzzer(fuzz_euroc_imu DEPS mvio::io)
mvio_add_fuzzer(fuzz_euroc_ground_truth DEPS mvio::io)
mvio_add_fuzzer(fuzz_euroc_image_list DEPS mvio::io)
# The image list's files are looked up among the real frames of the EuRoC fixture.
target_compile_definitions(fuzz_euroc_image_list PRIVATE
  MVIO_FUZZ_IMAGE_FOLDER="${PROJECT_SOURCE_DIR}/tests/fixtures/euroc_mini/mav0/cam0/data")
mvio_add_fuzzer(fuzz_euroc_camera_yaml DEPS mvio::io)
mvio_add_fuzzer(fuzz_kalibr_camchain DEPS mvio::io)
mvio_add_fuzzer(fuzz_imu_yaml DEPS mvio::io)
mvio_add_fuzzer(fuzz_trajectory DEPS mvio::io)
# loadRunConfig lives in mvio_pipeline, whose initialization.cc clang 14 does not compile (a
# lambda capturing a structured binding, C++20, clang 16 and later). The reader's own source
# is compiled into the target instead, with the dependencies of mvio_pipeline.
mvio_add_fuzzer(fuzz_run_config DEPS mvio::factors mvio::graph mvio::sim mvio::io mvio::frontend
                yaml-cpp)
target_sources(fuzz_run_config PRIVATE ${PROJECT_SOURCE_DIR}/src/pipeline/config.cc)
target_include_directories(fuzz_run_config PRIVATE ${PROJECT_SOURCE_DIR}/src/pipeline/include)
