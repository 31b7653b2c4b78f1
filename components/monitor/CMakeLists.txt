# nrmc-monitor: ps / topics / hz / echo / latency / watch over a running
# graph. nrmc_monitor holds the logic (statistics, formatting, the watch
# event rules: pure, unit-tested) and the subcommands, which reach DDS only
# through nrmc_runtime (runtime/builtin.h); main.cc only parses and dispatches.
add_library(nrmc_monitor STATIC
  args.cc commands.cc report.cc sample_format.cc stats.cc topic_table.cc watch_state.cc)
target_include_directories(nrmc_monitor PUBLIC ${PROJECT_SOURCE_DIR}/components)
target_link_libraries(nrmc_monitor PUBLIC nrmc_runtime)

add_executable(nrmc-monitor main.cc)
target_link_libraries(nrmc-monitor PRIVATE nrmc_monitor)
