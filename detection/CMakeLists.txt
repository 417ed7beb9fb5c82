# jishou::detection — what a detector says and what became of it: detections (type, region, the
# JSON reader), a detection's outcome and the truth-scorer interface, the crop; the YOLOv3 detector
# (OpenCV dnn), camera poses (COLMAP, Bundler), photos and image files, and the photos-to-cloud
# step that turns image boxes into 3D regions of the survey cloud.
jishou_add_room(detection)
target_link_libraries(jishou_detection ${JISHOU_ROOM_SCOPE} jishou::engine jishou::library)
if(JISHOU_ROOM_SCOPE STREQUAL "PUBLIC")
  target_link_libraries(jishou_detection PRIVATE jishou::opencv embree TBB::tbb ${CMAKE_DL_LIBS})
endif()
# libjishou_imaging.so (module/): OpenCV imgcodecs + dnn and OpenImageIO behind ImagingModule,
# loaded on first use (detection/imaging_module.hpp), built next to the jishou executable.
add_library(jishou_imaging MODULE module/libjishou_imaging.cpp)
set_target_properties(jishou_imaging PROPERTIES OUTPUT_NAME jishou_imaging PREFIX lib
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
target_include_directories(jishou_imaging PRIVATE ${PROJECT_BINARY_DIR}/rooms/detection)
find_package(OpenImageIO REQUIRED)
target_link_libraries(jishou_imaging PRIVATE jishou::opencv_io OpenImageIO::OpenImageIO)
jishou_warnings(jishou_imaging)
# The handshake's build id: this build tree (a module of another build is refused).
string(SHA256 JISHOU_IMAGING_BUILD_ID "${PROJECT_BINARY_DIR}")
string(SUBSTRING ${JISHOU_IMAGING_BUILD_ID} 0 12 JISHOU_IMAGING_BUILD_ID)
target_compile_definitions(jishou_imaging PRIVATE JISHOU_IMAGING_BUILD_ID="${JISHOU_IMAGING_BUILD_ID}")
set_source_files_properties(imaging_module.cpp PROPERTIES COMPILE_DEFINITIONS
  "JISHOU_IMAGING_BUILD_PATH=\"$<TARGET_FILE:jishou_imaging>\";JISHOU_IMAGING_BUILD_ID=\"${JISHOU_IMAGING_BUILD_ID}\"")
add_dependencies(jishou_detection jishou_imaging)
