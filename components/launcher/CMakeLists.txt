# nrmc_launcher: the process supervisor (fork/exec, output prefixing, restart
# policies, signal-driven stop), no DDS. nrmc-launch runs a compose file's
# process graph with it.
add_library(nrmc_launcher STATIC supervisor.cc)
target_include_directories(nrmc_launcher PUBLIC ${PROJECT_SOURCE_DIR}/components)

add_executable(nrmc-launch main.cc launcher.cc)
target_link_libraries(nrmc-launch PRIVATE nrmc_launcher nrmc_config)
