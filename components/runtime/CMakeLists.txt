# The only library that calls the DDS C API (docs/design.md, "Code shape").
add_library(nrmc_runtime STATIC
  qos.cc topic_table.cc participant.cc loop.cc component.cc status_reporter.cc messages.cc node_main.cc
  scheduling.cc       # --cpus, --rt-priority (docs/design.md "Real-time scheduling")
  frame_order.cc      # which frame can be the next (docs/design.md "Clocks")
  rate_watch.cc       # whether a fixed-rate source keeps its rate (docs/design.md "Real-time scheduling")
  writer_identity.cc  # who may write a topic (user_data identity, docs/design.md "Writer identity")
  run_source.cc       # camera-sim's and video-source's start gate and end (docs/design.md "Run phases")
  builtin.cc     # discovery: DCPSParticipant/Publication/Subscription snapshots (nrmc-monitor)
  raw_topic.cc)  # serialized samples: take and write CDR (nrmc-record, nrmc-replay)
target_include_directories(nrmc_runtime PUBLIC ${PROJECT_SOURCE_DIR}/components)
target_link_libraries(nrmc_runtime PUBLIC
  nrmc_core nrmc_config nrmc_security CycloneDDS::ddsc
  nrmc_idl_common nrmc_idl_camera nrmc_idl_vision nrmc_idl_model nrmc_idl_control nrmc_idl_system)
