# nrmc-bridge: the graph's topics and the Foxglove views live over the Foxglove
# WebSocket protocol (docs/design.md, "Live bridge"). websocketpp (Debian
# libwebsocketpp-dev) over standalone asio (libasio-dev); client messages are
# parsed with nlohmann-json (nlohmann-json3-dev). deploy/install.sh installs all three.
find_package(websocketpp CONFIG QUIET)
find_path(NRMC_ASIO_INCLUDE_DIR asio.hpp)
find_package(nlohmann_json 3 CONFIG QUIET)
if(NOT websocketpp_FOUND OR NOT NRMC_ASIO_INCLUDE_DIR OR NOT nlohmann_json_FOUND)
  message(FATAL_ERROR "nrmc-bridge needs websocketpp, standalone asio and nlohmann-json "
                      "(found: websocketpp ${websocketpp_FOUND}, asio.hpp ${NRMC_ASIO_INCLUDE_DIR}, "
                      "nlohmann_json ${nlohmann_json_FOUND}): "
                      "apt-get install libwebsocketpp-dev libasio-dev nlohmann-json3-dev (deploy/install.sh)")
endif()
find_package(Threads REQUIRED)

# The WebSocket server alone, in C++17: websocketpp 0.8.2's headers do not
# compile as C++20 (template-ids on constructors). Its header uses only std.
add_library(nrmc_ws STATIC ws_server.cc)
set_target_properties(nrmc_ws PROPERTIES CXX_STANDARD 17)
target_compile_definitions(nrmc_ws PRIVATE ASIO_STANDALONE)
target_include_directories(nrmc_ws PUBLIC ${PROJECT_SOURCE_DIR}/components)
target_include_directories(nrmc_ws SYSTEM PRIVATE ${NRMC_ASIO_INCLUDE_DIR})
target_link_libraries(nrmc_ws PRIVATE websocketpp::websocketpp Threads::Threads)

# The protocol (channels, sessions: pure, unit-tested) and the bridge itself.
add_library(nrmc_bridge STATIC channels.cc session.cc bridge.cc)
target_include_directories(nrmc_bridge PUBLIC ${PROJECT_SOURCE_DIR}/components)
target_link_libraries(nrmc_bridge PUBLIC nrmc_runtime nrmc_foxglove PRIVATE nrmc_ws nrmc_idl_text nlohmann_json::nlohmann_json)

add_executable(nrmc-bridge main.cc)
target_link_libraries(nrmc-bridge PRIVATE nrmc_bridge)
