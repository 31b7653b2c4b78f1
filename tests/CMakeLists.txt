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

if(NRMC_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(nrmc-bench-core bench/core_bench.cc)
  target_link_libraries(nrmc-bench-core PRIVATE nrmc_core benchmark::benchmark_main)
endif()
