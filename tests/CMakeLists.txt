include(GoogleTest)
# One test executable per *_test.cc under tests/core (mirrors components/core).
file(GLOB NRMC_CORE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/core/*_test.cc)
foreach(test_source IN LISTS NRMC_CORE_TESTS)
  get_filename_component(test_name ${test_source} NAME_WE)
  add_executable(${test_name} ${test_source})
  target_link_libraries(${test_name} PRIVATE nrmc_core nrmc::opencv_calib3d GTest::gtest_main)
  gtest_discover_tests(${test_name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()

# tests/experiment: the experiment library (plots, reduced suites).
file(GLOB NRMC_EXPERIMENT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/experiment/*_test.cc)
foreach(test_source IN LISTS NRMC_EXPERIMENT_TESTS)
  get_filename_component(test_name ${test_source} NAME_WE)
  add_executable(${test_name} ${test_source})
  target_link_libraries(${test_name} PRIVATE nrmc_experiment GTest::gtest_main)
  gtest_discover_tests(${test_name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
endforeach()

# tests/config: configuration files (parsing, ranges, compose rules, conversions).
file(GLOB NRMC_CONFIG_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/config/*_test.cc)
foreach(test_source IN LISTS NRMC_CONFIG_TESTS)
  get_filename_component(test_name ${test_source} NAME_WE)
  add_executable(${test_name} ${test_source})
  target_link_libraries(${test_name} PRIVATE nrmc_config GTest::gtest_main)
  gtest_discover_tests(${test_name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()

# tests/launcher: the supervisor (sh children) and nrmc-launch end to end
# (stand-in shell executables); the tests find nrmc-launch via NRMC_LAUNCH_BINARY.
file(GLOB NRMC_LAUNCHER_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/launcher/*_test.cc)
foreach(test_source IN LISTS NRMC_LAUNCHER_TESTS)
  get_filename_component(test_name ${test_source} NAME_WE)
  add_executable(${test_name} ${test_source})
  target_link_libraries(${test_name} PRIVATE nrmc_launcher GTest::gtest_main)
  target_compile_definitions(${test_name} PRIVATE NRMC_LAUNCH_BINARY="$<TARGET_FILE:nrmc-launch>")
  add_dependencies(${test_name} nrmc-launch)
  gtest_discover_tests(${test_name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)
endforeach()

# tests/runtime: the DDS runtime (message checks, QoS profiles, the loopback
# configuration, real endpoints on loopback; each endpoint test has its own domain).
file(GLOB NRMC_RUNTIME_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/runtime/*_test.cc)
foreach(test_source IN LISTS NRMC_RUNTIME_TESTS)
  get_filename_component(test_name ${test_source} NAME_WE)
  add_executable(${test_name} ${test_source})
  target_link_libraries(${test_name} PRIVATE nrmc_runtime GTest::gtest_main)
  target_compile_definitions(${test_name} PRIVATE NRMC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${test_name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)
endforeach()

# tests/integration: the five executables and nrmc-launch end to end over DDS
# (lockstep equivalence with the in-process driver, restarts, signals, CLI,
# malformed samples). One gtest executable per *_test.cc; the tests find the
# binaries through compile definitions. RUN_SERIAL: the machine has 2 cores
# and the realtime runs are timing-sensitive. Run them with `ctest -L integration`.
file(GLOB NRMC_INTEGRATION_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/integration/*_test.cc)
foreach(test_source IN LISTS NRMC_INTEGRATION_TESTS)
  get_filename_component(test_name ${test_source} NAME_WE)
  set(test_target integration_${test_name})
  add_executable(${test_target} ${test_source})
  target_link_libraries(${test_target} PRIVATE nrmc_runtime nrmc_config nrmc_core GTest::gtest_main)
  target_compile_definitions(${test_target} PRIVATE
    NRMC_BUILD_DIR="${PROJECT_BINARY_DIR}"
    NRMC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    NRMC_LAUNCH_BINARY="$<TARGET_FILE:nrmc-launch>"
    NRMC_CAMERA_SIM_BINARY="$<TARGET_FILE:camera-sim>"
    NRMC_FEATURE_TRACKER_BINARY="$<TARGET_FILE:feature-tracker>"
    NRMC_MANIFOLD_LEARNER_BINARY="$<TARGET_FILE:manifold-learner>"
    NRMC_PREDICTOR_BINARY="$<TARGET_FILE:predictor>"
    NRMC_SERVO_CONTROLLER_BINARY="$<TARGET_FILE:servo-controller>")
  add_dependencies(${test_target} camera-sim feature-tracker manifold-learner predictor servo-controller nrmc-launch)
  gtest_discover_tests(${test_target} DISCOVERY_TIMEOUT 60
    PROPERTIES TIMEOUT 300 LABELS integration RUN_SERIAL TRUE)
endforeach()

if(NRMC_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(nrmc-bench-core bench/core_bench.cc)
  target_link_libraries(nrmc-bench-core PRIVATE nrmc_core benchmark::benchmark_main)
endif()
