# nrmc_config: the processes' configuration files (protobuf text format):
# loading, range and cross-field validation, conversion to the core structs.
file(GLOB NRMC_CONFIG_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(nrmc_config STATIC ${NRMC_CONFIG_SOURCES})
target_include_directories(nrmc_config PUBLIC ${PROJECT_SOURCE_DIR}/components)
target_link_libraries(nrmc_config PUBLIC nrmc_core nrmc_proto)
