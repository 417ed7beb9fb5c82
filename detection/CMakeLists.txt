# jishou::detection — what a detector says and what became of it: detections (type, region, the
# JSON reader), a detection's outcome and the truth-scorer interface, the crop; the YOLOv3 detector
# (OpenCV dnn), camera poses (COLMAP, Bundler), photos and image files, and the photos-to-cloud
# step that turns image boxes into 3D regions of the survey cloud.
find_package(OpenImageIO REQUIRED)
jishou_add_room(detection)
target_link_libraries(jishou_detection ${JISHOU_ROOM_SCOPE} jishou::engine jishou::library)
if(JISHOU_ROOM_SCOPE STREQUAL "PUBLIC")
  target_link_libraries(jishou_detection PRIVATE jishou::opencv OpenImageIO::OpenImageIO embree TBB::tbb)
endif()
