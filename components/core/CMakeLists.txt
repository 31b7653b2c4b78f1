# nrmc_core: the motion-canceling algorithms as plain C++ (Eigen, OpenCV), no DDS.
file(GLOB NRMC_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc ${CMAKE_CURRENT_SOURCE_DIR}/stages/*.cc)
add_library(nrmc_core STATIC ${NRMC_CORE_SOURCES})
target_include_directories(nrmc_core PUBLIC ${PROJECT_SOURCE_DIR}/components)
target_link_libraries(nrmc_core PUBLIC Eigen3::Eigen nrmc::opencv_core nrmc::opencv_imgproc)
