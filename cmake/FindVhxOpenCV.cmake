# Finds the OpenCV modules vhx's I/O and evaluation layers use (core, imgproc,
# imgcodecs) and provides VhxOpenCV::core, VhxOpenCV::imgproc and
# VhxOpenCV::imgcodecs.
#
# OpenCV's own package config is used where it is installed. Debian ships that
# file only in libopencv-dev, which pulls in every module (VTK and Qt among
# them); with just libopencv-{core,imgproc,imgcodecs}-dev installed, the
# headers and libraries are found directly.
include(FindPackageHandleStandardArgs)

find_package(OpenCV QUIET CONFIG COMPONENTS core imgproc imgcodecs)
if(OpenCV_FOUND)
  # calib3d (StereoSGBM, the peer of vhx's matcher in `vhx eval --stereo`) is optional.
  find_package(OpenCV QUIET CONFIG COMPONENTS calib3d)
  if(TARGET opencv_calib3d AND NOT TARGET VhxOpenCV::calib3d)
    add_library(VhxOpenCV::calib3d INTERFACE IMPORTED)
    set_target_properties(VhxOpenCV::calib3d PROPERTIES INTERFACE_LINK_LIBRARIES opencv_calib3d)
  endif()
  foreach(m core imgproc imgcodecs)
    if(NOT TARGET VhxOpenCV::${m})
      add_library(VhxOpenCV::${m} INTERFACE IMPORTED)
      set_target_properties(VhxOpenCV::${m} PROPERTIES INTERFACE_LINK_LIBRARIES opencv_${m})
    endif()
  endforeach()
  set(VhxOpenCV_VERSION ${OpenCV_VERSION})
  find_package_handle_standard_args(VhxOpenCV REQUIRED_VARS OpenCV_DIR VERSION_VAR VhxOpenCV_VERSION)
  return()
endif()

find_path(VhxOpenCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4)
foreach(m core imgproc imgcodecs)
  find_library(VhxOpenCV_${m}_LIBRARY NAMES opencv_${m})
  list(APPEND _vhx_cv_libs VhxOpenCV_${m}_LIBRARY)
endforeach()
if(VhxOpenCV_INCLUDE_DIR AND EXISTS "${VhxOpenCV_INCLUDE_DIR}/opencv2/core/version.hpp")
  file(STRINGS "${VhxOpenCV_INCLUDE_DIR}/opencv2/core/version.hpp" _v REGEX "#define CV_VERSION_(MAJOR|MINOR|REVISION) ")
  string(REGEX REPLACE ".*MAJOR ([0-9]+).*" "\\1" _maj "${_v}")
  string(REGEX REPLACE ".*MINOR ([0-9]+).*" "\\1" _min "${_v}")
  string(REGEX REPLACE ".*REVISION ([0-9]+).*" "\\1" _rev "${_v}")
  set(VhxOpenCV_VERSION "${_maj}.${_min}.${_rev}")
endif()
find_package_handle_standard_args(VhxOpenCV
  REQUIRED_VARS VhxOpenCV_INCLUDE_DIR ${_vhx_cv_libs}
  VERSION_VAR VhxOpenCV_VERSION)
if(VhxOpenCV_FOUND)
  foreach(m core imgproc imgcodecs)
    if(NOT TARGET VhxOpenCV::${m})
      add_library(VhxOpenCV::${m} UNKNOWN IMPORTED)
      set_target_properties(VhxOpenCV::${m} PROPERTIES
        IMPORTED_LOCATION "${VhxOpenCV_${m}_LIBRARY}"
        INTERFACE_INCLUDE_DIRECTORIES "${VhxOpenCV_INCLUDE_DIR}")
    endif()
  endforeach()
  set_property(TARGET VhxOpenCV::imgproc APPEND PROPERTY INTERFACE_LINK_LIBRARIES VhxOpenCV::core)
  find_library(VhxOpenCV_calib3d_LIBRARY NAMES opencv_calib3d)
  if(VhxOpenCV_calib3d_LIBRARY AND NOT TARGET VhxOpenCV::calib3d)
    add_library(VhxOpenCV::calib3d UNKNOWN IMPORTED)
    set_target_properties(VhxOpenCV::calib3d PROPERTIES
      IMPORTED_LOCATION "${VhxOpenCV_calib3d_LIBRARY}"
      INTERFACE_INCLUDE_DIRECTORIES "${VhxOpenCV_INCLUDE_DIR}"
      INTERFACE_LINK_LIBRARIES "VhxOpenCV::core;VhxOpenCV::imgproc")
  endif()
  mark_as_advanced(VhxOpenCV_calib3d_LIBRARY)
  set_property(TARGET VhxOpenCV::imgcodecs APPEND PROPERTY INTERFACE_LINK_LIBRARIES VhxOpenCV::core)
endif()
mark_as_advanced(VhxOpenCV_INCLUDE_DIR ${_vhx_cv_libs})
