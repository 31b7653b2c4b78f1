# Files on disk: framed records (model store, recordings).
add_library(nrmc_storage STATIC crc32c.cc record_io.cc model_store.cc)
target_include_directories(nrmc_storage PUBLIC ${PROJECT_SOURCE_DIR}/components)
target_link_libraries(nrmc_storage PUBLIC nrmc_core nrmc_proto)
