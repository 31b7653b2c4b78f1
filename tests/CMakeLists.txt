include(GoogleTest)

# tests/support: what every test folder shares (temporary directories,
# spawning and reading processes); header-only.
add_library(nrmc_test_support INTERFACE)
target_include_directories(nrmc_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(nrmc_test_support INTERFACE GTest::gtest)

# nrmc_add_tests(DIR LIBS ... [PREFIX p] [TIMEOUT s] [LABEL l] [SERIAL] [DEFINES ...] [DEPENDS ...]):
# one GoogleTest executable per DIR/*_test.cc (mirroring components/), linked
# with LIBS and registered with ctest.
function(nrmc_add_tests dir)
  cmake_parse_arguments(T "SERIAL" "PREFIX;TIMEOUT;LABEL;LOCK" "LIBS;DEFINES;DEPENDS" ${ARGN})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 600)
  endif()
  # OpenBLAS's pthread pool (loaded by every binary through core and OpenCV) spins
  # ~180 ms at each process's start: one thread, as nrmc-launch gives its children.
  set(properties TIMEOUT ${T_TIMEOUT} ENVIRONMENT OPENBLAS_NUM_THREADS=1)
  if(T_LABEL)
    list(APPEND properties LABELS ${T_LABEL})
  endif()
  if(T_SERIAL)
    list(APPEND properties RUN_SERIAL TRUE)
  endif()
  if(T_LOCK)
    list(APPEND properties RESOURCE_LOCK ${T_LOCK})
  endif()
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*_test.cc)
  foreach(source IN LISTS sources)
    get_filename_component(name ${source} NAME_WE)
    set(target ${T_PREFIX}${name})
    add_executable(${target} ${source})
    target_link_libraries(${target} PRIVATE ${T_LIBS} nrmc_test_support GTest::gtest_main)
    if(T_DEFINES)
      target_compile_definitions(${target} PRIVATE ${T_DEFINES})
    endif()
    if(T_DEPENDS)
      add_dependencies(${target} ${T_DEPENDS})
    endif()
    gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 PROPERTIES ${properties})
  endforeach()
endfunction()

# tests/core: the mathematics.
nrmc_add_tests(core LIBS nrmc_core nrmc::opencv_calib3d)
# tests/storage: framed record files and the model store (atomic writes, corrupt files, kills).
nrmc_add_tests(storage LIBS nrmc_storage TIMEOUT 300)
# tests/mcap: the MCAP writer and reader (layout, torn and damaged files, recovery).
find_package(ZLIB REQUIRED)
nrmc_add_tests(mcap LIBS nrmc_mcap ZLIB::ZLIB TIMEOUT 120)
# tests/video_source: the calibration file and the frames of a video the test
# writes (real video in; no DDS).
nrmc_add_tests(video_source PREFIX video_source_ LIBS nrmc_video_source nrmc_core nrmc::opencv_videoio TIMEOUT 120)
# tests/foxglove: the Foxglove views' bytes (foxglove/views.h).
nrmc_add_tests(foxglove PREFIX foxglove_ LIBS nrmc_foxglove TIMEOUT 60)
# tests/simulate: nrmc-simulate's command line (the executable, run by path).
nrmc_add_tests(simulate LIBS nrmc_core TIMEOUT 120
  DEFINES NRMC_SIMULATE_BINARY="$<TARGET_FILE:nrmc-simulate>"
  DEPENDS nrmc-simulate)
# tests/experiment: the experiment library (plots, reduced suites).
nrmc_add_tests(experiment LIBS nrmc_experiment TIMEOUT 900)
# tests/scenarios: every compose file's run in process (the graph's numbers:
# tests/integration/graph_test.cc ties them), with what each must reach.
nrmc_add_tests(scenarios LIBS nrmc_config nrmc_core TIMEOUT 600 DEFINES NRMC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# tests/config: configuration files (parsing, ranges, compose rules, conversions,
# warnings; compose/*.pbtxt read from the source tree).
nrmc_add_tests(config LIBS nrmc_config DEFINES NRMC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# tests/launcher: the supervisor (sh children) and nrmc-launch end to end
# (stand-in shell executables); the tests find nrmc-launch via NRMC_LAUNCH_BINARY.
nrmc_add_tests(launcher LIBS nrmc_launcher TIMEOUT 120
  DEFINES NRMC_LAUNCH_BINARY="$<TARGET_FILE:nrmc-launch>" NRMC_SECURITY_BINARY="$<TARGET_FILE:nrmc-security>"
          NRMC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  DEPENDS nrmc-launch nrmc-security)
# tests/runtime: the DDS runtime (message checks, QoS profiles, the loopback
# configuration, real endpoints on loopback; each endpoint test has its own domain).
nrmc_add_tests(runtime LIBS nrmc_runtime TIMEOUT 120 DEFINES NRMC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# tests/integration: the five executables and nrmc-launch end to end over DDS
# (lockstep equivalence with the in-process driver, restarts, signals, CLI,
# malformed samples); the tests find the binaries through compile definitions.
# SERIAL: the machine has 2 cores and the realtime runs are timing-sensitive.
# Run them alone with `ctest -L integration`.
# The executables of the graph, for the tests that spawn it (integration,
# multihost): their paths as compile definitions (tests/integration/process_util.h).
set(NRMC_GRAPH_BINARIES nrmc-camera-sim nrmc-feature-tracker nrmc-manifold-learner nrmc-predictor nrmc-servo-controller nrmc-launch
    nrmc-video-source)
set(NRMC_GRAPH_DEFINES
  NRMC_BUILD_DIR="${PROJECT_BINARY_DIR}"
  NRMC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  NRMC_LAUNCH_BINARY="$<TARGET_FILE:nrmc-launch>"
  NRMC_CAMERA_SIM_BINARY="$<TARGET_FILE:nrmc-camera-sim>"
  NRMC_FEATURE_TRACKER_BINARY="$<TARGET_FILE:nrmc-feature-tracker>"
  NRMC_MANIFOLD_LEARNER_BINARY="$<TARGET_FILE:nrmc-manifold-learner>"
  NRMC_PREDICTOR_BINARY="$<TARGET_FILE:nrmc-predictor>"
  NRMC_SERVO_CONTROLLER_BINARY="$<TARGET_FILE:nrmc-servo-controller>"
  NRMC_MONITOR_BINARY="$<TARGET_FILE:nrmc-monitor>")
# nrmc-launch --inventory starts nrmc-monitor as each host's watcher.
list(APPEND NRMC_GRAPH_BINARIES nrmc-monitor)
nrmc_add_tests(integration PREFIX integration_ LIBS nrmc_runtime nrmc_config nrmc_core nrmc_storage nrmc::opencv_videoio TIMEOUT 300
  LABEL integration SERIAL
  DEFINES ${NRMC_GRAPH_DEFINES}
  DEPENDS ${NRMC_GRAPH_BINARIES})

# tests/monitor: nrmc-monitor (discovery snapshots, QoS compatibility, hz,
# echo, latency) against real graphs on loopback. DDS domains 180..189.
nrmc_add_tests(monitor PREFIX monitor_ LIBS nrmc_monitor nrmc_runtime nrmc_config nrmc_core TIMEOUT 300
  LABEL integration SERIAL
  DEFINES ${NRMC_GRAPH_DEFINES}
  DEPENDS ${NRMC_GRAPH_BINARIES})
# tests/recorder: nrmc-record / nrmc-replay / nrmc-record inspect (framed
# recordings of serialized samples, SIGKILLed recorders, truncated files,
# bit-identical lockstep replay through tracker and predictor, the video of a
# run judged by ffprobe). DDS domains 190..199, 20 and 75.
nrmc_add_tests(recorder PREFIX recorder_ LIBS nrmc_recorder nrmc_foxglove nrmc_runtime nrmc_storage nrmc_config nrmc_core
  nrmc::opencv_imgcodecs TIMEOUT 300
  LABEL integration SERIAL
  DEFINES ${NRMC_GRAPH_DEFINES} NRMC_RECORD_BINARY="$<TARGET_FILE:nrmc-record>" NRMC_REPLAY_BINARY="$<TARGET_FILE:nrmc-replay>"
  DEPENDS ${NRMC_GRAPH_BINARIES} nrmc-record nrmc-replay)

# tests/bridge: nrmc-bridge (the channel table, client sessions and hostile
# messages; the npm client @foxglove/ws-protocol as the judge during a lockstep
# run, deploy/npm-judge.sh installing it). DDS domains 70..74.
find_package(nlohmann_json 3 CONFIG REQUIRED)
nrmc_add_tests(bridge PREFIX bridge_ LIBS nrmc_bridge nrmc_recorder nrmc_runtime nlohmann_json::nlohmann_json TIMEOUT 400
  LABEL integration SERIAL
  DEFINES ${NRMC_GRAPH_DEFINES} NRMC_BRIDGE_BINARY="$<TARGET_FILE:nrmc-bridge>" NRMC_RECORD_BINARY="$<TARGET_FILE:nrmc-record>"
  DEPENDS ${NRMC_GRAPH_BINARIES} nrmc-bridge nrmc-record)
target_link_libraries(bridge_channels_test PRIVATE nrmc_idl_text)

# tests/security: DDS Security (deploy/security-pki.sh credentials, an intruder of
# another CA, a writer without permission, the read-only monitor, tshark finding
# no plaintext, the launcher's credential check). DDS domains 200..209.
add_executable(security_probe security/security_probe.cc)
target_link_libraries(security_probe PRIVATE nrmc_runtime)
nrmc_add_tests(security PREFIX security_ LIBS nrmc_runtime nrmc_config nrmc_core TIMEOUT 400
  LABEL integration SERIAL
  DEFINES ${NRMC_GRAPH_DEFINES} NRMC_SECURITY_BINARY="$<TARGET_FILE:nrmc-security>"
          NRMC_SECURITY_PROBE_BINARY="$<TARGET_FILE:security_probe>" NRMC_RECORD_BINARY="$<TARGET_FILE:nrmc-record>"
  DEPENDS ${NRMC_GRAPH_BINARIES} nrmc-security security_probe nrmc-record)

# tests/shm: images over shared memory (iceoryx) end to end: lockstep over
# shared memory == over UDP == in process, and the traps (no RouDi, RouDi
# killed, a foreign RouDi, a reader that never takes). iceoryx has one RouDi per machine: RESOURCE_LOCK
# iceoryx for every test that starts one. DDS domains 60..69, 56, 57.
nrmc_add_tests(shm PREFIX shm_ LIBS nrmc_launcher nrmc_runtime nrmc_config nrmc_core TIMEOUT 400
  LABEL integration SERIAL LOCK iceoryx
  DEFINES ${NRMC_GRAPH_DEFINES}
  DEPENDS ${NRMC_GRAPH_BINARIES})
target_include_directories(shm_shared_memory_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/integration)

# The image hop's transport baseline over UDP or shared memory (the project's
# own ping-pong; deploy/bench-realtime.sh): it must print "p50_us p99_us".
# Domain 66; it starts its own RouDi (RESOURCE_LOCK iceoryx).
add_executable(nrmc-bench-image-hop bench/image_hop.cc)
target_link_libraries(nrmc-bench-image-hop PRIVATE nrmc_launcher nrmc_runtime)
add_executable(nrmc-keep-awake bench/keep_awake.cc)
target_link_libraries(nrmc-keep-awake PRIVATE nrmc_runtime)
add_test(NAME ImageHopBench.PrintsOneWayLatencyOverSharedMemory
  COMMAND nrmc-bench-image-hop --seconds 1 --rate 100 --shared-memory --domain 66)
set_tests_properties(ImageHopBench.PrintsOneWayLatencyOverSharedMemory PROPERTIES
  LABELS integration RUN_SERIAL TRUE RESOURCE_LOCK iceoryx TIMEOUT 60 PASS_REGULAR_EXPRESSION "(^|\n)[0-9.]+ [0-9.]+\n")

# deploy/ddsperf.sh: the transport baseline on the project's configuration
# (the DDS tools); domain 176; it must print a one-way latency.
add_test(NAME DdsperfScript.PrintsOneWayLatency
  COMMAND bash ${PROJECT_SOURCE_DIR}/deploy/ddsperf.sh --domain 176 --seconds 3 200)
set_tests_properties(DdsperfScript.PrintsOneWayLatency PROPERTIES
  LABELS integration RUN_SERIAL TRUE TIMEOUT 60 PASS_REGULAR_EXPRESSION "200 B   p50 +[0-9.]+   p99 +[0-9.]+")

# tests/multihost: nrmc-launch --inventory across network namespace hosts the
# tests create themselves (deploy/netns-hosts.sh: veth pairs to a bridge in its
# own namespace, nothing in the root namespace); lockstep equivalence with the
# in-process driver, components really in their namespaces, traffic over the
# veths, SIGINT/SIGKILL leave nothing. Needs root (skipped with the reason
# otherwise). DDS domains 160..169. Run them alone with `ctest -L multihost`.
nrmc_add_tests(multihost PREFIX multihost_ TIMEOUT 400
  LABEL multihost SERIAL
  DEFINES ${NRMC_GRAPH_DEFINES}
  DEPENDS ${NRMC_GRAPH_BINARIES})

# tests/package: the installed package (docs/design.md, "Installed layout"): `cmake --install`
# into a temporary prefix and a consumer project outside the tree (tests/package/consumer)
# with find_package(nrmc) and with pkg-config; as root only (skipped otherwise), `cpack -G DEB`,
# apt-get install of the .deb, its nrmc-launch on the installed compose file, apt-get remove.
# It installs everything: it depends on every executable and library (cmake/NrmcInstall.cmake).
# DDS domains 30..39.
nrmc_add_tests(package PREFIX package_ TIMEOUT 900 LABEL integration SERIAL
  DEFINES ${NRMC_GRAPH_DEFINES} NRMC_CMAKE_COMMAND="${CMAKE_COMMAND}" NRMC_CPACK_COMMAND="${CMAKE_CPACK_COMMAND}"
          NRMC_CMAKE_GENERATOR="${CMAKE_GENERATOR}" NRMC_CXX_COMPILER="${CMAKE_CXX_COMPILER}"
          NRMC_VERSION="${PROJECT_VERSION}"
  DEPENDS ${NRMC_GRAPH_BINARIES})

if(NRMC_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(nrmc-bench-core bench/core_bench.cc)
  target_link_libraries(nrmc-bench-core PRIVATE nrmc_core benchmark::benchmark_main)
  # Incremental PCA update vs batch recompute; its own main prints a summary table.
  add_executable(nrmc-bench-pca bench/pca_update_bench.cc)
  target_link_libraries(nrmc-bench-pca PRIVATE nrmc_core benchmark::benchmark)
  # nrmc's side of the scikit-learn comparison (deploy/bench-pca.sh).
  add_executable(nrmc-bench-pca-sklearn bench/pca_sklearn_bench.cc)
  target_link_libraries(nrmc-bench-pca-sklearn PRIVATE nrmc_core)
endif()
