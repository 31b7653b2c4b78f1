# Where nrmc's files go, built and installed (docs/design.md, "Installed layout"),
# included at the end of the top-level CMakeLists.txt, once every target exists.

# The executables: every executable target of components/ (nrmc-launch, the
# components' nrmc-camera-sim ..., the tools). They are built into one directory,
# build/bin, as they are installed into <prefix>/bin, so nrmc-launch finds the
# others next to itself in both (components/launcher/layout.h).
set(NRMC_EXECUTABLES)
get_property(nrmc_dirs DIRECTORY ${PROJECT_SOURCE_DIR} PROPERTY SUBDIRECTORIES)
foreach(dir IN LISTS nrmc_dirs)
  if(NOT dir MATCHES "^${PROJECT_SOURCE_DIR}/components/")
    continue()
  endif()
  get_property(targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
  foreach(t IN LISTS targets)
    get_target_property(type ${t} TYPE)
    if(type STREQUAL "EXECUTABLE")
      list(APPEND NRMC_EXECUTABLES ${t})
    endif()
  endforeach()
endforeach()
set_target_properties(${NRMC_EXECUTABLES} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

# `cmake --install` (GNUInstallDirs): executables → bin; the static libraries of the
# CMake package → lib; their public headers → include/nrmc/<folder>/ (and the
# idlc/protoc headers they include → include/nrmc/); IDL and protobuf schemas →
# share/nrmc/idl; compose files → share/nrmc/compose; the loopback Cyclone
# configuration and security-pki.sh → share/nrmc; docs → share/doc/nrmc.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS ${NRMC_EXECUTABLES} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# The libraries a program outside the tree links (targets nrmc::core, nrmc::runtime, ...):
# the DDS-free algorithms, configuration, DDS types and the runtime with their dependencies.
set(NRMC_PACKAGE_LIBRARIES core config proto security runtime
    idl_common idl_camera idl_vision idl_model idl_control idl_system)
set(nrmc_generated_headers)
foreach(name IN LISTS NRMC_PACKAGE_LIBRARIES)
  set(t nrmc_${name})
  set_target_properties(${t} PROPERTIES EXPORT_NAME ${name})
  add_library(nrmc::${name} ALIAS ${t})
  # Include directories of the tree (components/, build/idl) hold in the build only;
  # installed, every header is under include/nrmc.
  foreach(property INTERFACE_INCLUDE_DIRECTORIES INTERFACE_SYSTEM_INCLUDE_DIRECTORIES)
    get_target_property(dirs ${t} ${property})
    if(dirs)
      set(wrapped)
      foreach(d IN LISTS dirs)
        list(APPEND wrapped "$<BUILD_INTERFACE:${d}>")
      endforeach()
      set_target_properties(${t} PROPERTIES ${property} "${wrapped}")
    endif()
  endforeach()
  target_include_directories(${t} INTERFACE $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/nrmc>)
  if(name MATCHES "^idl_|^proto$")
    get_target_property(sources ${t} SOURCES)
    foreach(s IN LISTS sources)
      if(s MATCHES "\\.h$")  # idlc's <module>.h, protoc's <schema>.pb.h
        list(APPEND nrmc_generated_headers ${s})
      endif()
    endforeach()
  endif()
endforeach()
# The headers are C++20 (the project's standard): a usage requirement of every target.
target_compile_features(nrmc_core INTERFACE cxx_std_20)
list(TRANSFORM NRMC_PACKAGE_LIBRARIES PREPEND nrmc_ OUTPUT_VARIABLE nrmc_package_targets)
install(TARGETS ${nrmc_package_targets} EXPORT nrmcTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
list(REMOVE_DUPLICATES nrmc_generated_headers)
install(FILES ${nrmc_generated_headers} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/nrmc)
foreach(folder core config runtime security)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/components/${folder} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/nrmc
          FILES_MATCHING PATTERN "*.h")
endforeach()

set(nrmc_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/nrmc)
install(EXPORT nrmcTargets NAMESPACE nrmc:: DESTINATION ${nrmc_cmake_dir})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/nrmcConfig.cmake.in
  ${PROJECT_BINARY_DIR}/nrmcConfig.cmake INSTALL_DESTINATION ${nrmc_cmake_dir})
# 0.x: a minor version may break the API.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/nrmcConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/nrmcConfig.cmake ${PROJECT_BINARY_DIR}/nrmcConfigVersion.cmake
              ${PROJECT_SOURCE_DIR}/cmake/FindNrmcOpenCV.cmake ${PROJECT_SOURCE_DIR}/cmake/FindNrmcOpenBLAS.cmake
        DESTINATION ${nrmc_cmake_dir})

# pkg-config: the same libraries, in link order; relocatable (prefix from the .pc's own place).
file(RELATIVE_PATH NRMC_PC_PREFIX_FROM_PCFILEDIR /${CMAKE_INSTALL_LIBDIR}/pkgconfig /)
set(NRMC_PC_LIBS)
foreach(name runtime security config proto idl_system idl_control idl_model idl_vision idl_camera idl_common core)
  string(APPEND NRMC_PC_LIBS " -lnrmc_${name}")
endforeach()
configure_file(${PROJECT_SOURCE_DIR}/cmake/nrmc.pc.in ${PROJECT_BINARY_DIR}/nrmc.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/nrmc.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

install(DIRECTORY ${PROJECT_SOURCE_DIR}/idl/ DESTINATION ${CMAKE_INSTALL_DATADIR}/nrmc/idl
        FILES_MATCHING PATTERN "*.idl" PATTERN "*.proto")
install(DIRECTORY ${PROJECT_SOURCE_DIR}/compose/ DESTINATION ${CMAKE_INSTALL_DATADIR}/nrmc/compose
        FILES_MATCHING PATTERN "*.pbtxt")
install(FILES ${PROJECT_SOURCE_DIR}/deploy/cyclonedds-loopback.xml DESTINATION ${CMAKE_INSTALL_DATADIR}/nrmc)
install(PROGRAMS ${PROJECT_SOURCE_DIR}/deploy/security-pki.sh DESTINATION ${CMAKE_INSTALL_DATADIR}/nrmc)
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/BENCHMARKS.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR})

# `cpack -G DEB` (run from the build directory): the package nrmc, installed under
# /usr. Its dependencies are the Debian packages of the shared libraries the
# executables link (dpkg-shlibdeps) and those of what nrmc starts by name:
# iox-roudi (iceoryx, shared memory) and openssl (security-pki.sh). Executables
# are stripped; the static libraries, headers and the CMake package are in it too
# (building against them needs the -dev packages, listed as Suggests).
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME nrmc)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_VENDOR "nrmc")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "non-rigid motion canceling over Cyclone DDS")
set(CPACK_PACKAGE_DESCRIPTION "Predictive visual servoing that cancels a periodic non-rigid motion (Santosh & Jawahar,
Non-Rigid Motion Canceling): five processes (camera-sim, feature-tracker,
manifold-learner, predictor, servo-controller) over Eclipse Cyclone DDS, started by
nrmc-launch from a compose file (/usr/share/nrmc/compose), with the tools
nrmc-monitor, nrmc-record, nrmc-replay, nrmc-bridge, nrmc-security, nrmc-simulate and
nrmc-experiment; the libraries and headers for find_package(nrmc) and pkg-config.")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)  # nrmc_<version>_<arch>.deb
set(CPACK_DEBIAN_PACKAGE_MAINTAINER "nrmc maintainers <nrmc@localhost>")
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "iceoryx, openssl")
set(CPACK_DEBIAN_PACKAGE_SUGGESTS
    "iproute2, openssh-client, cyclonedds-dev, libeigen3-dev, libopenblas-dev, libopencv-core-dev, libopencv-imgproc-dev, libopencv-video-dev, libprotobuf-dev, libssl-dev")
include(CPack)

# tests/package installs everything: every installed target first.
if(TARGET package_package_test)
  add_dependencies(package_package_test ${NRMC_EXECUTABLES} ${nrmc_package_targets})
endif()
