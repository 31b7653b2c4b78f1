# nrmc_security: DDS Security documents (governance, permissions, the Cyclone
# <Security> section) and the launcher's credential check (OpenSSL); no DDS.
# nrmc-security writes the documents from the topic table (docs/design.md, "Security").
find_package(OpenSSL REQUIRED)  # Debian libssl-dev
find_path(NRMC_DDS_SECURITY_DIR libdds_security_auth.so
          PATHS /usr/lib/x86_64-linux-gnu/libddsc0debian /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/libddsc0debian
          NO_DEFAULT_PATH)
if(NOT NRMC_DDS_SECURITY_DIR)
  message(FATAL_ERROR "Cyclone DDS security plugins (libdds_security_auth.so) not found")
endif()
add_library(nrmc_security STATIC policy.cc credentials.cc)
target_include_directories(nrmc_security PUBLIC ${PROJECT_SOURCE_DIR}/components)
target_compile_definitions(nrmc_security PRIVATE NRMC_DDS_SECURITY_DIR="${NRMC_DDS_SECURITY_DIR}")
target_link_libraries(nrmc_security PUBLIC nrmc_core PRIVATE OpenSSL::Crypto)

add_executable(nrmc-security main.cc)
target_link_libraries(nrmc-security PRIVATE nrmc_security nrmc_runtime nrmc_config)
