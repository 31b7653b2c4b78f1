add_executable(nrmc-simulate main.cc)
target_link_libraries(nrmc-simulate PRIVATE nrmc_core nrmc_config)
