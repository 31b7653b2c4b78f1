add_library(nrmc_predictor STATIC predictor_node.cc)
target_link_libraries(nrmc_predictor PUBLIC nrmc_runtime)
add_executable(predictor main.cc)
target_link_libraries(predictor PRIVATE nrmc_predictor)
