find_package(GTest REQUIRED)
include(GoogleTest)

# Tests that read ../shared/data find it here; they skip with a message when it is absent.
get_filename_component(MVIO_SHARED_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)

function(mvio_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_DEPS} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    MVIO_SHARED_DATA_DIR="${MVIO_SHARED_DATA_DIR}"
    MVIO_FIXTURES_DIR="${CMAKE_CURRENT_SOURCE_DIR}/fixtures"
    MVIO_CLI_PATH="$<TARGET_FILE:mvio>")
  mvio_set_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

mvio_add_test(test_geometry SOURCES geometry/test_so3.cc geometry/test_manifold_laws.cc
              DEPS mvio::imu)
mvio_add_test(test_imu SOURCES imu/test_preintegration.cc imu/test_covariance.cc
              imu/test_euler.cc imu/test_real_imu.cc DEPS mvio::imu mvio::sim mvio::io
              mvio::experiments)
mvio_add_test(test_factors SOURCES factors/test_factors.cc graph/test_graph_basics.cc
              graph/test_batch_solver.cc graph/test_isam2.cc graph/test_pose_graph.cc
              factors/test_structureless.cc
              DEPS mvio::factors mvio::sim)
# test_fuzz_regressions replays the fuzzers' inputs, the run configuration's (pipeline) too.
mvio_add_test(test_io SOURCES io/test_readers.cc io/test_dataset.cc io/test_fuzz_regressions.cc
              DEPS mvio::io mvio::pipeline)
mvio_add_test(test_cli SOURCES cli/test_cli.cc DEPS mvio::io nlohmann_json::nlohmann_json)
add_dependencies(test_cli mvio)
mvio_add_test(test_eval SOURCES eval/test_trajectory_eval.cc io/test_trajectory_io.cc DEPS mvio::eval)
add_dependencies(test_eval mvio)
mvio_add_test(test_vision SOURCES vision/test_camera.cc vision/test_triangulation.cc DEPS mvio::vision)
mvio_add_test(test_pipeline SOURCES pipeline/test_estimator.cc pipeline/test_config.cc pipeline/test_initialization.cc DEPS mvio::pipeline mvio::experiments)
mvio_add_test(test_sim SOURCES sim/test_trajectory.cc DEPS mvio::sim)
mvio_add_test(test_renderer SOURCES sim/test_renderer.cc DEPS mvio::sim mvio::io mvio::opencv)
add_dependencies(test_renderer mvio)
mvio_add_test(test_replay SOURCES sim/test_replay.cc DEPS mvio::experiments mvio::io)
add_dependencies(test_replay mvio)
mvio_add_test(test_cli_run SOURCES cli/test_cli_run.cc DEPS mvio::io nlohmann_json::nlohmann_json)
add_dependencies(test_cli_run mvio)
mvio_add_test(test_cli_sequences SOURCES cli/test_cli_sequences.cc DEPS mvio::core nlohmann_json::nlohmann_json)
add_dependencies(test_cli_sequences mvio)
mvio_add_test(test_frontend SOURCES frontend/test_tracker.cc DEPS mvio::frontend mvio::sim mvio::io)
mvio_add_test(test_faults SOURCES pipeline/test_faults.cc DEPS mvio::experiments)
mvio_add_test(test_vio_pipeline SOURCES pipeline/test_vio_pipeline.cc
              DEPS mvio::pipeline mvio::eval mvio::sim mvio::io mvio::experiments)
mvio_add_test(test_determinism SOURCES pipeline/test_determinism.cc DEPS mvio::pipeline mvio::sim)
add_dependencies(test_determinism mvio)

# In a sanitized build (scripts/sanitize.sh), a canary per kind of check: each commits the
# error and passes only if the sanitizer reports it (and so fails if the flags were lost).
if(MVIO_SANITIZE)
  add_executable(sanitizer_canary sanitizer/canary.cc)
  foreach(mode_report "address;heap-overflow;AddressSanitizer: heap-buffer-overflow"
                      "address;use-after-free;AddressSanitizer: heap-use-after-free"
                      "undefined;int-overflow;runtime error: signed integer overflow")
    list(GET mode_report 0 sanitizer)
    list(GET mode_report 1 mode)
    list(GET mode_report 2 report)
    if(NOT MVIO_SANITIZE MATCHES "${sanitizer}")
      continue()
    endif()
    add_test(NAME SanitizerCanary.${mode} COMMAND sanitizer_canary ${mode})
    # Exit with an error code instead of aborting: ctest fails a test killed by a signal.
    set_tests_properties(SanitizerCanary.${mode} PROPERTIES PASS_REGULAR_EXPRESSION "${report}"
      ENVIRONMENT "ASAN_OPTIONS=halt_on_error=1:abort_on_error=0;UBSAN_OPTIONS=halt_on_error=1")
  endforeach()
endif()
