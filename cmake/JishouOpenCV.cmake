# Debian ships OpenCVConfig.cmake only in the heavy libopencv-dev meta package (GTK, contrib...).
# jishou needs core, imgproc, imgcodecs and dnn: find those libraries directly. jishou::opencv is
# core + imgproc (light: the CLI links them); jishou::opencv_io adds imgcodecs and dnn (about 140
# shared libraries: GDAL, HDF5, …), linked only by the imaging module and by tests that craft images.
find_path(JISHOU_OPENCV_INCLUDE opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
add_library(jishou_opencv INTERFACE)
target_include_directories(jishou_opencv SYSTEM INTERFACE ${JISHOU_OPENCV_INCLUDE})
foreach(component core imgproc)
  find_library(JISHOU_OPENCV_${component} opencv_${component} REQUIRED)
  target_link_libraries(jishou_opencv INTERFACE ${JISHOU_OPENCV_${component}})
endforeach()
add_library(jishou::opencv ALIAS jishou_opencv)
add_library(jishou_opencv_io INTERFACE)
target_link_libraries(jishou_opencv_io INTERFACE jishou_opencv)
foreach(component imgcodecs dnn)
  find_library(JISHOU_OPENCV_${component} opencv_${component} REQUIRED)
  target_link_libraries(jishou_opencv_io INTERFACE ${JISHOU_OPENCV_${component}})
endforeach()
add_library(jishou::opencv_io ALIAS jishou_opencv_io)
