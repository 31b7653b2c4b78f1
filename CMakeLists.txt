cmake_minimum_required(VERSION 3.25)
project(nrmc VERSION 0.1.0 LANGUAGES C CXX)  # C: the idlc-generated type support

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)

option(NRMC_BUILD_TESTS "Build unit and integration tests" ON)
option(NRMC_BUILD_BENCHMARKS "Build Google Benchmark programs" ON)
# libFuzzer harnesses (tests/fuzz, run by deploy/fuzz.sh): clang only, in a
# build directory of their own; every library is then built with ASan, UBSan
# and coverage instrumentation. Build the target nrmc-fuzzers alone.
option(NRMC_BUILD_FUZZERS "Build the libFuzzer harnesses (clang)" OFF)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
# Debian's split OpenCV packages ship no CMake config; cmake/FindNrmcOpenCV.cmake
# makes imported targets nrmc::opencv_<module> for the modules we use.
find_package(NrmcOpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d video)
# videoio (its FFmpeg back-end: libavcodec, libx264): nrmc-record video, the video source.
find_package(NrmcOpenCV REQUIRED COMPONENTS videoio)

find_package(CycloneDDS REQUIRED)   # C API and idlc (Debian cyclonedds-dev)
find_package(Protobuf REQUIRED)     # configuration and compose files

add_compile_options(-Wall -Wextra -Wpedantic)
if(NRMC_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang" OR NOT CMAKE_C_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "NRMC_BUILD_FUZZERS needs clang (-DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++)")
  endif()
  # Any UB stops the run (no recovery); asserts stay on (Eigen's bounds checks).
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer -O1 -gline-tables-only)
  add_link_options(-fsanitize=address,undefined)
endif()

add_subdirectory(idl)

add_subdirectory(components/core)
add_subdirectory(components/config)
add_subdirectory(components/runtime)
add_subdirectory(components/storage)
add_subdirectory(components/mcap)
add_subdirectory(components/foxglove)
add_subdirectory(components/camera_sim)
add_subdirectory(components/feature_tracker)
add_subdirectory(components/manifold_learner)
add_subdirectory(components/predictor)
add_subdirectory(components/servo_controller)
add_subdirectory(components/simulate)
add_subdirectory(components/experiment)
add_subdirectory(components/security)
add_subdirectory(components/launcher)
add_subdirectory(components/monitor)
add_subdirectory(components/recorder)
add_subdirectory(components/bridge)
add_subdirectory(components/video_source)

if(NRMC_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()

if(NRMC_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

# build/bin, `cmake --install`, the CMake package and nrmc.pc (docs/design.md, "Installed layout").
include(NrmcInstall)
