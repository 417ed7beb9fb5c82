# Debian ships OpenCVConfig.cmake only in the heavy libopencv-dev meta package (GTK, contrib...).
# jishou needs core, imgproc, imgcodecs and dnn: find those libraries directly.
find_path(JISHOU_OPENCV_INCLUDE opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
add_library(jishou_opencv INTERFACE)
target_include_directories(jishou_opencv SYSTEM INTERFACE ${JISHOU_OPENCV_INCLUDE})
foreach(component core imgproc imgcodecs dnn)
  find_library(JISHOU_OPENCV_${component} opencv_${component} REQUIRED)
  target_link_libraries(jishou_opencv INTERFACE ${JISHOU_OPENCV_${component}})
endforeach()
add_library(jishou::opencv ALIAS jishou_opencv)
