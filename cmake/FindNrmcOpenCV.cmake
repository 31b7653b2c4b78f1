# Finds individual OpenCV 4 modules installed from Debian's split -dev packages
# (libopencv-core-dev, libopencv-imgproc-dev, ...), which ship no OpenCVConfig.cmake.
# Defines imported targets nrmc::opencv_<component> and NrmcOpenCV_FOUND.
find_path(NrmcOpenCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4)
set(NrmcOpenCV_FOUND TRUE)
if(NOT NrmcOpenCV_INCLUDE_DIR)
  set(NrmcOpenCV_FOUND FALSE)
  message(SEND_ERROR "OpenCV headers not found: install libopencv-core-dev (bash deploy/install.sh)")
endif()
foreach(component IN LISTS NrmcOpenCV_FIND_COMPONENTS)
  find_library(NrmcOpenCV_${component}_LIBRARY NAMES opencv_${component})
  if(NOT NrmcOpenCV_${component}_LIBRARY)
    set(NrmcOpenCV_FOUND FALSE)
    message(SEND_ERROR "OpenCV module '${component}' not found: install libopencv-${component}-dev (bash deploy/install.sh)")
  elseif(NOT TARGET nrmc::opencv_${component})
    add_library(nrmc::opencv_${component} UNKNOWN IMPORTED)
    set_target_properties(nrmc::opencv_${component} PROPERTIES
      IMPORTED_LOCATION "${NrmcOpenCV_${component}_LIBRARY}"
      INTERFACE_INCLUDE_DIRECTORIES "${NrmcOpenCV_INCLUDE_DIR}")
  endif()
endforeach()
