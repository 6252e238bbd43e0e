mvio_add_module(sim SOURCES trajectory.cc imu_simulator.cc vio_scenario.cc renderer.cc
                recorded_trajectory.cc
                DEPS mvio::imu mvio::vision)
# See MVIO_SANITIZE_RENDERER (top-level CMakeLists.txt): in a sanitized build the renderer
# alone is compiled without the checks (with UBSan's alone, its Eigen expressions are not
# inlined and the rendered tests still run 10x slower).
if(MVIO_SANITIZE AND NOT MVIO_SANITIZE_RENDERER)
  set_source_files_properties(renderer.cc PROPERTIES COMPILE_OPTIONS -fno-sanitize=all)
endif()
