cmake_minimum_required(VERSION 3.25)
project(mvio VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(MVIO_BUILD_TESTS "Build the GoogleTest suite" ON)
option(MVIO_BUILD_BENCH "Build the Google Benchmark executable mvio_bench" ON)
option(MVIO_WERROR "Treat warnings as errors" ON)
# Sanitizers for every target (scripts/sanitize.sh sets address,undefined with clang). Any
# report aborts: -fno-sanitize-recover makes UBSan stop instead of printing and going on.
set(MVIO_SANITIZE "" CACHE STRING "Sanitizers for every target, e.g. address,undefined")
# The synthetic renderer's per-pixel loops (test input, not estimator code) ran the rendered
# tests 10-50x slower under the sanitizers; by default the renderer alone is built without.
option(MVIO_SANITIZE_RENDERER "Build the synthetic image renderer with the sanitizers too" OFF)
if(MVIO_SANITIZE)
  add_compile_options(-fsanitize=${MVIO_SANITIZE} -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${MVIO_SANITIZE})
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(fmt REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
# OpenCV is private to io (image files) and frontend (corners, KLT, RANSAC). Debian ships
# OpenCV's CMake config only in the meta-package libopencv-dev, which pulls in VTK, Qt and
# more, so the six component packages mvio needs are found here directly.
find_path(OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
add_library(mvio_opencv INTERFACE)
target_include_directories(mvio_opencv SYSTEM INTERFACE ${OPENCV_INCLUDE_DIR})
foreach(component calib3d features2d video imgcodecs imgproc core)
  find_library(OPENCV_${component}_LIBRARY opencv_${component} REQUIRED)
  target_link_libraries(mvio_opencv INTERFACE ${OPENCV_${component}_LIBRARY})
endforeach()
add_library(mvio::opencv ALIAS mvio_opencv)
# SuiteSparse's CCOLAMD (constrained fill-reducing ordering for iSAM2); Debian ships no CMake
# config for it.
find_library(CCOLAMD_LIBRARY ccolamd REQUIRED)
find_path(SUITESPARSE_INCLUDE_DIR ccolamd.h PATH_SUFFIXES suitesparse REQUIRED)

include(cmake/MvioModule.cmake)

add_subdirectory(src/core)
add_subdirectory(src/geometry)
add_subdirectory(src/imu)
add_subdirectory(src/graph)
add_subdirectory(src/vision)
add_subdirectory(src/frontend)
add_subdirectory(src/factors)
add_subdirectory(src/io)
add_subdirectory(src/eval)
add_subdirectory(src/sim)
add_subdirectory(src/pipeline)
add_subdirectory(src/experiments)
add_subdirectory(apps)

if(MVIO_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MVIO_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# libFuzzer targets for the readers (clang only; scripts/fuzz.sh builds and runs them).
option(MVIO_FUZZ "Build the libFuzzer targets in fuzz/" OFF)
if(MVIO_FUZZ)
  add_subdirectory(fuzz)
endif()
