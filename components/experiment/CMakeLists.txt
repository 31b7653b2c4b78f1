# nrmc_experiment: the paper's experiments and ablations over the core library,
# with OpenCV-drawn plots; nrmc-experiment runs them and writes the report.
add_library(nrmc_experiment STATIC plot.cc suites.cc table.cc textured_suite.cc)
target_include_directories(nrmc_experiment PUBLIC ${PROJECT_SOURCE_DIR}/components)
target_link_libraries(nrmc_experiment PUBLIC nrmc_core nrmc::opencv_imgcodecs)

add_executable(nrmc-experiment main.cc)
target_link_libraries(nrmc-experiment PRIVATE nrmc_experiment)
