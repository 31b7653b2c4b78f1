# nrmc_core: the motion-canceling algorithms as plain C++ (Eigen, OpenCV), no DDS.
file(GLOB NRMC_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc ${CMAKE_CURRENT_SOURCE_DIR}/stages/*.cc)
add_library(nrmc_core STATIC ${NRMC_CORE_SOURCES})
target_include_directories(nrmc_core PUBLIC ${PROJECT_SOURCE_DIR}/components)
target_link_libraries(nrmc_core PUBLIC Eigen3::Eigen nrmc::opencv_core nrmc::opencv_imgproc nrmc::opencv_video)
# PCA's Gram matrices and symmetric eigensolver (core/leading_svd.cc): OpenBLAS's
# BLAS and LAPACK (Debian libopenblas-dev; kernels chosen at run time for the
# CPU, so the build stays -march=x86-64). docs/design.md, "PCA algorithm".
find_package(NrmcOpenBLAS REQUIRED)  # cmake/FindNrmcOpenBLAS.cmake: nrmc::openblas
target_link_libraries(nrmc_core PRIVATE nrmc::openblas)
